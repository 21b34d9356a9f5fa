"""The launch wrapper every mission program runs in (DESIGN.md: arm → take off → hand over to the program → land).

``Launcher`` is a ``Companion`` around a ``MissionProgram``. Its command sequence follows the commander's
PX4-like rules (``fcu.commander``):

1. ARM, sent at every step until the status says armed (ARM is accepted only disarmed, landed and with an
   estimate; a refusal is retried, its reason kept in ``VehicleStatus.reason``);
2. TAKEOFF to ``altitude_m`` [m] above the arming point, once, at the first step that sees the vehicle armed
   (TAKEOFF is accepted only from ARMED);
3. nothing while the commander climbs; the take-off ends in HOLD, and the hover counts as settled in HOLD
   with the estimated speed below ``settled_speed_m_s``;
4. hand-over: the program's first set-point together with OFFBOARD (OFFBOARD needs a live set-point stream:
   the harness delivers the set-point before the commands), then the program's outputs at every step;
5. once the program is done, with ``land_at_end``: LAND, and finished when the commander has disarmed
   (auto-disarm at touchdown). Without it the program keeps being stepped (it decides what to stream while the
   harness lingers) and the launcher is finished when the program is done.

Failsafes of the launch (``Launch``): no command is sent while the estimate is missing or not finite (the
commander would arm on it); the launch fails when the flight controller reports a failsafe (e.g. the battery
failsafe's landing) or when the vehicle is not hovering settled ``timeout_s`` after the first step (the reason
carries the commander's last refusal). A failed launcher is finished; while the vehicle is still armed it sends
LAND when airborne, DISARM when on the ground.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from uavgnc.core.clock import us_to_seconds
from uavgnc.core.messages import CommandKind, FlightMode, Odometry, TrajectorySetpoint, VehicleCommand, VehicleStatus
from uavgnc.core.params import check_positive, unit
from uavgnc.mission.companion import CompanionInputs, CompanionOutputs


def _healthy(odometry: Odometry) -> bool:
    """Whether the estimate's position, orientation and velocity are all finite."""
    return bool(np.all(np.isfinite(odometry.position)) and np.all(np.isfinite(odometry.orientation))
                and np.all(np.isfinite(odometry.linear_velocity_body)))


def _check_timeout(owner: str, timeout_s: float) -> None:
    if not (isinstance(timeout_s, (int, float)) and timeout_s > 0):
        raise ValueError(f"{owner}.timeout_s must be > 0 (inf: no timeout), got {timeout_s!r}")


class Launch:
    """Arm, request a take-off to ``altitude_m`` [m] above the arming point, then wait until the commander
    holds and the speed is below ``settled_speed_m_s`` [m/s] (steps 1–3 and the failsafes of the module
    docstring; ``timeout_s`` [s] counts from the first step).

    ``step`` returns the commands to send while launching, and None once the vehicle is ready for offboard; after
    a failure (``failed``, with ``reason``) it returns no commands.
    """

    def __init__(self, altitude_m: float, settled_speed_m_s: float = 0.05, timeout_s: float = math.inf) -> None:
        check_positive("Launch", altitude_m=altitude_m, settled_speed_m_s=settled_speed_m_s)
        _check_timeout("Launch", timeout_s)
        self.altitude_m = altitude_m
        self.settled_speed_m_s = settled_speed_m_s
        self.timeout_s = timeout_s
        self._takeoff_sent = False
        self._t0_us: int | None = None
        self.failed = False
        self.reason = ""

    def _fail(self, reason: str) -> tuple[VehicleCommand, ...]:
        self.failed, self.reason = True, reason
        return ()

    def step(self, t_us: int, status: VehicleStatus, odometry: Odometry) -> tuple[VehicleCommand, ...] | None:
        if self._t0_us is None:
            self._t0_us = t_us
        if self.failed:
            return ()
        healthy = _healthy(odometry)
        if self._takeoff_sent and healthy and status.mode is FlightMode.HOLD \
                and float(np.linalg.norm(odometry.linear_velocity_body)) < self.settled_speed_m_s:
            return None
        if status.failsafe:
            return self._fail(f"flight controller failsafe: {status.reason}")
        if us_to_seconds(t_us - self._t0_us) > self.timeout_s:
            why = status.reason if healthy else "the state estimate is not finite"
            return self._fail(f"no take-off within {self.timeout_s:g} s: {why}")
        if not healthy:
            return ()
        if self._takeoff_sent:
            return ()
        if status.armed:
            self._takeoff_sent = True
            return (VehicleCommand(t_us, CommandKind.TAKEOFF, self.altitude_m),)
        return (VehicleCommand(t_us, CommandKind.ARM),)


@dataclass(frozen=True)
class LaunchParams:
    """How a ``Launcher`` starts and ends a program."""

    altitude_m: float = unit("m", 1.0, "take-off altitude above the arming point")
    settled_speed_m_s: float = unit("m/s", 0.05, "speed below which the take-off hover counts as settled")
    timeout_s: float = unit("s", 60.0, "not hovering settled this long after the first step: the launch fails "
                            "(inf: wait)")
    land_at_end: bool = unit("", False, "land when the program is done; finished once disarmed")

    def __post_init__(self) -> None:
        check_positive("LaunchParams", altitude_m=self.altitude_m, settled_speed_m_s=self.settled_speed_m_s)
        _check_timeout("LaunchParams", self.timeout_s)


@dataclass(frozen=True)
class ProgramInputs:
    """What a mission program gets at each step once airborne: time [µs], the flight controller's estimate and
    status (never None here), and the messages of its ``subscriptions`` since the previous step."""

    t_us: int
    odometry: Odometry
    status: VehicleStatus
    messages: tuple[tuple[str, Any], ...] = ()


class MissionProgram(Protocol):
    """A mission program run by a ``Launcher`` after the launch.

    ``begin`` is called once, at the settled hover, and gives the first set-point (sent with OFFBOARD); ``fly``
    is called at every later step; ``done`` says the program is over; ``phase`` names where it is. Optional:
    ``observe(inputs: CompanionInputs)``, called at every step from the first one (also while launching and
    without an estimate), to take in sensor messages; ``subscriptions``, as for a ``Companion``.
    """

    def begin(self, inputs: ProgramInputs) -> TrajectorySetpoint: ...

    def fly(self, inputs: ProgramInputs) -> CompanionOutputs: ...

    @property
    def done(self) -> bool: ...

    @property
    def phase(self) -> str: ...


class _Phase(enum.Enum):
    LAUNCHING = "launching"
    PROGRAM = "program"
    LANDING = "landing"
    DONE = "done"
    FAILED = "failed"


class Launcher:
    """The launch wrapper (module docstring): a ``Companion`` that launches, then runs ``program``.

    Attributes:
        launch: the ``Launch`` (its ``reason`` says why a launch failed); handover_us: when OFFBOARD was sent
            (None before).
    """

    def __init__(self, program: MissionProgram, params: LaunchParams | None = None) -> None:
        self.program = program
        self.params = p = params or LaunchParams()
        self.launch = Launch(p.altitude_m, p.settled_speed_m_s, p.timeout_s)
        self._phase = _Phase.LAUNCHING
        self.handover_us: int | None = None

    @property
    def subscriptions(self) -> tuple[str, ...]:
        return tuple(getattr(self.program, "subscriptions", ()) or ())

    @property
    def finished(self) -> bool:
        if self._phase is _Phase.PROGRAM:
            return not self.params.land_at_end and self.program.done
        return self._phase in (_Phase.DONE, _Phase.FAILED)

    @property
    def failed(self) -> bool:
        return self._phase is _Phase.FAILED

    @property
    def stage(self) -> str:
        """``launching``, the program's ``phase``, ``landing``, ``done`` or ``failed``."""
        return self.program.phase if self._phase is _Phase.PROGRAM else self._phase.value

    def step(self, inputs: CompanionInputs) -> CompanionOutputs:
        observe = getattr(self.program, "observe", None)
        if observe is not None:
            observe(inputs)
        t, status, odom = inputs.t_us, inputs.status, inputs.odometry
        if status is None or odom is None:
            return CompanionOutputs()
        if self._phase is _Phase.LAUNCHING:
            commands = self.launch.step(t, status, odom)
            if self.launch.failed:
                self._phase = _Phase.FAILED
            elif commands is not None:
                return CompanionOutputs(commands)
            else:
                self._phase, self.handover_us = _Phase.PROGRAM, t
                setpoint = self.program.begin(ProgramInputs(t, odom, status, inputs.messages))
                return CompanionOutputs((VehicleCommand(t, CommandKind.OFFBOARD),), setpoint)
        if self._phase is _Phase.PROGRAM:
            out = self.program.fly(ProgramInputs(t, odom, status, inputs.messages))
            if self.params.land_at_end and self.program.done:
                self._phase = _Phase.LANDING
                return CompanionOutputs((*out.commands, VehicleCommand(t, CommandKind.LAND)), out.setpoint,
                                        out.transforms, out.vision, out.messages)
            return out
        if self._phase is _Phase.LANDING and not status.armed:
            self._phase = _Phase.DONE
        if self._phase is _Phase.FAILED and status.armed and status.mode is not FlightMode.LAND:
            kind = CommandKind.DISARM if status.mode is FlightMode.ARMED else CommandKind.LAND
            return CompanionOutputs((VehicleCommand(t, kind),))
        return CompanionOutputs()


class LaunchedMission:
    """Base of a mission program that is its own ``Companion``: ``step``, ``finished`` and ``stage`` go through
    a ``Launcher`` around it (``self.launcher``); subclasses implement ``MissionProgram``."""

    def __init__(self, launch: LaunchParams) -> None:
        self.launcher = Launcher(self, launch)  # type: ignore[arg-type]  # the subclass is the program

    def step(self, inputs: CompanionInputs) -> CompanionOutputs:
        return self.launcher.step(inputs)

    @property
    def finished(self) -> bool:
        return self.launcher.finished

    @property
    def stage(self) -> str:
        return self.launcher.stage
