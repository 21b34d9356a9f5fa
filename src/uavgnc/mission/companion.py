"""The companion-computer contract: what a mission sees and what it may send to the flight controller.

Like a real companion computer behind MAVROS, a companion gets the flight controller's state estimate and
status (never ground truth) and answers with commander requests and offboard set-points. A companion that needs
sensor messages (e.g. the range-finder tower for VFH*) lists their topics in an optional ``subscriptions``
attribute; the harness delivers what was published on them since the previous step in
``CompanionInputs.messages``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from uavgnc.core.messages import Odometry, TrajectorySetpoint, TransformStamped, VehicleCommand, VehicleStatus


@dataclass(frozen=True)
class CompanionInputs:
    """What the companion receives at each of its steps.

    Attributes:
        t_us: current time [µs].
        odometry: the flight controller's estimate (map ENU / base_link FLU), None before the first one.
        status: the commander's status, None before the first one.
        messages: ``(topic, message)`` pairs published since the previous step on the topics the companion
            lists in its optional ``subscriptions`` attribute (empty when it lists none).
    """

    t_us: int
    odometry: Odometry | None
    status: VehicleStatus | None
    messages: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class CompanionOutputs:
    """What the companion sends: commander requests (in order), at most one set-point (in the flight
    controller's frame), the TF edges it estimates (e.g. ``map → odom`` from a localization filter), and the
    external-vision odometry it feeds the flight controller's estimator (``vision``: the VO it pre-processed,
    e.g. height-compensated by the altimeter-bias KF of §4.4.2; only when the harness routes VO through the
    companion). ``messages`` are ``(topic, message)`` pairs the companion publishes for the team's other nodes
    and the log (mission state transitions, the picture sent to the ground station, ...)."""

    commands: tuple[VehicleCommand, ...] = ()
    setpoint: TrajectorySetpoint | None = None
    transforms: tuple[TransformStamped, ...] = ()
    vision: tuple[Odometry, ...] = ()
    messages: tuple[tuple[str, Any], ...] = ()


class Companion(Protocol):
    """A companion-computer program, stepped at its own rate by the harness.

    ``step`` is called with strictly increasing ``inputs.t_us``; ``finished`` tells the harness it may
    stop the run early (the mission is over). An optional ``subscriptions: tuple[str, ...]`` attribute
    names the sensor topics whose messages the harness delivers in ``CompanionInputs.messages``.
    """

    def step(self, inputs: CompanionInputs) -> CompanionOutputs: ...

    @property
    def finished(self) -> bool: ...


class ProgramSequence:
    """Companion programs flown one after the other (the simplest mission state machine), e.g. a take-off from
    a pad then a vision landing on another: each program runs until it is ``done`` and sends nothing more; the
    sequence is finished when the last is done or any has ``failed``. ``probe(index, inputs)``, if given, sees
    every step (a test reads the ground truth there)."""

    def __init__(self, programs: Sequence[Any], probe: Callable[[int, CompanionInputs], None] | None = None) -> None:
        self.programs, self.index, self.probe = list(programs), 0, probe
        self.subscriptions = tuple(dict.fromkeys(t for p in programs for t in getattr(p, "subscriptions", ())))

    @property
    def finished(self) -> bool:
        return self.index >= len(self.programs) or any(p.failed for p in self.programs)

    def step(self, inputs: CompanionInputs) -> CompanionOutputs:
        while self.index < len(self.programs):
            if self.probe is not None:
                self.probe(self.index, inputs)
            program = self.programs[self.index]
            out = program.step(inputs)
            if not program.done or out.commands or out.setpoint is not None:
                return out
            self.index += 1
        return CompanionOutputs()
