"""Commander: the flight-mode state machine (arm, take-off, hold, offboard, land, disarm, failsafe).

Modes (``FlightMode``) and what each one asks of the position controller (``TrajectorySetpoint``, ENU):

- DISARMED: nothing (motors off).  ARMED: on the ground, motors idling (no set-point).
- TAKEOFF: climb at ``takeoff_speed`` above the point where TAKEOFF was accepted (a position ramp with
  velocity feed-forward), then HOLD at the target once within ``takeoff_acceptance_m`` of its height.
- HOLD: keep the position and heading at entry.
- OFFBOARD: the companion's latest valid ``TrajectorySetpoint``.
- LAND: keep x, y and heading, descend at ``land_speed``; when the land detector says landed → DISARMED.

Rules (PX4-like; every refusal is a return value plus ``VehicleStatus.reason``, never an exception):

- ARM only when disarmed, landed and with a healthy estimate; DISARM only when landed (or on the ground).
- TAKEOFF only from ARMED. HOLD and LAND only when airborne (TAKEOFF, HOLD, OFFBOARD, LAND).
- OFFBOARD needs the vehicle armed and a valid set-point received within ``setpoint_timeout_s`` (PX4 wants
  the set-point stream before the switch); from ARMED the vehicle takes off following the set-points.
- Failsafe: in OFFBOARD, no set-point for ``setpoint_timeout_s`` → HOLD with ``failsafe``; set-points
  coming back during that hold return to OFFBOARD (PX4 ≥ 1.14 clears a hold failsafe when its condition
  clears); still nothing after ``failsafe_hold_s`` → LAND (stays LAND until a new command).
- Auto-disarm: landed in HOLD/OFFBOARD/LAND after having been airborne; ARMED without take-off for
  ``preflight_disarm_s`` (PX4 COM_DISARM_PRFLT).
- Low battery (``handle_battery``; PX4 BAT_LOW_THR with COM_LOW_BAT_ACT = land): once the remaining charge
  is below ``low_battery_fraction`` (or the pack reports empty) the battery is *low* for good (latched: a
  coulomb count only falls). Airborne in TAKEOFF, HOLD or OFFBOARD → LAND here with ``failsafe`` (a take-off
  that has not lifted off yet is aborted: DISARMED); ARM, TAKEOFF, HOLD and OFFBOARD are refused while low;
  LAND and DISARM stay allowed. Without battery messages nothing changes.

Set-point freshness is judged on the set-point's own stamp ``t_us``: the companion shares the lockstep
clock of the simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavgnc.core.messages import (
    BatteryState,
    CommandKind,
    FlightMode,
    Odometry,
    TrajectorySetpoint,
    VehicleCommand,
    VehicleStatus,
)
from uavgnc.core.params import check_positive, unit
from uavgnc.core.rotations import yaw_of_quat

_AIRBORNE = (FlightMode.TAKEOFF, FlightMode.HOLD, FlightMode.OFFBOARD, FlightMode.LAND)


@dataclass(frozen=True)
class CommanderParams:
    """Take-off, landing and failsafe settings."""

    takeoff_altitude_m: float = unit("m", 1.0, "take-off height when TAKEOFF carries no altitude")
    max_takeoff_altitude_m: float = unit("m", 20.0, "largest accepted take-off height")
    takeoff_speed_m_s: float = unit("m/s", 0.5, "climb speed of TAKEOFF (PX4 MPC_TKO_SPEED)")
    takeoff_acceptance_m: float = unit("m", 0.1, "TAKEOFF → HOLD when this close to the target height")
    land_speed_m_s: float = unit("m/s", 0.5, "descent speed of LAND (PX4 MPC_LAND_SPEED)")
    setpoint_timeout_s: float = unit("s", 0.5, "offboard set-point loss → failsafe HOLD (PX4 COM_OF_LOSS_T)")
    failsafe_hold_s: float = unit("s", 3.0, "failsafe HOLD this long without set-points → LAND")
    preflight_disarm_s: float = unit("s", 10.0, "ARMED without take-off this long → disarm (inf: never)")
    low_battery_fraction: float = unit("-", 0.15, "remaining charge below which the commander lands "
                                       "(PX4 BAT_LOW_THR, COM_LOW_BAT_ACT = land; 0: never)")

    def __post_init__(self) -> None:
        check_positive(
            type(self).__name__,
            takeoff_altitude_m=self.takeoff_altitude_m,
            max_takeoff_altitude_m=self.max_takeoff_altitude_m,
            takeoff_speed_m_s=self.takeoff_speed_m_s,
            takeoff_acceptance_m=self.takeoff_acceptance_m,
            land_speed_m_s=self.land_speed_m_s,
            setpoint_timeout_s=self.setpoint_timeout_s,
            failsafe_hold_s=self.failsafe_hold_s,
        )
        if not self.preflight_disarm_s > 0:
            raise ValueError(f"{type(self).__name__}.preflight_disarm_s must be > 0, got {self.preflight_disarm_s!r}")
        if not 0.0 <= self.low_battery_fraction < 1.0:
            raise ValueError(f"{type(self).__name__}.low_battery_fraction must be in [0, 1), "
                             f"got {self.low_battery_fraction!r}")


def setpoint_problem(sp: TrajectorySetpoint) -> str:
    """Why ``sp`` cannot be tracked ('' if it can): every axis needs a position, velocity or acceleration."""
    fields = (sp.position.tolist(), sp.velocity.tolist(), sp.acceleration.tolist())
    if any(math.isinf(v) for f in fields for v in f):
        return "set-point has infinite values"
    if math.isinf(sp.yaw) or math.isinf(sp.yaw_rate):
        return "set-point has an infinite yaw or yaw rate"
    for i, axis in enumerate("xyz"):
        if not any(math.isfinite(f[i]) for f in fields):
            return f"set-point controls nothing on axis {axis}"
    return ""


class Commander:
    """Flight-mode state machine; see the module docstring for the rules.

    Args:
        params: take-off, landing and failsafe settings.
    """

    def __init__(self, params: CommanderParams | None = None) -> None:
        self.params = params or CommanderParams()
        p = self.params
        self._timeout_us = round(p.setpoint_timeout_s * 1e6)
        self._failsafe_hold_us = round(p.failsafe_hold_s * 1e6)
        self._preflight_us = round(p.preflight_disarm_s * 1e6) if math.isfinite(p.preflight_disarm_s) else None
        self.mode = FlightMode.DISARMED
        self.failsafe = False
        self.reason = ""
        self.landed = True
        self.has_taken_off = False
        self.home: np.ndarray | None = None
        self._now_us = 0
        self._mode_t_us = 0
        self._failsafe_t_us = 0
        self._sp: TrajectorySetpoint | None = None
        self._sp_t_us: int | None = None
        self._target = np.zeros(3)  # hold / take-off target / land point [m]
        self._yaw = 0.0
        self._takeoff_z0 = 0.0
        self.battery: BatteryState | None = None  # latest battery state (None: none received)
        self.battery_low = False

    @property
    def armed(self) -> bool:
        return self.mode is not FlightMode.DISARMED

    @property
    def status(self) -> VehicleStatus:
        return VehicleStatus(self._now_us, self.mode, self.armed, self.landed, self.failsafe, self.reason)

    def _set_mode(self, mode: FlightMode, t_us: int, reason: str) -> None:
        self.mode, self._mode_t_us, self.reason = mode, t_us, reason
        if mode is FlightMode.DISARMED:
            self.failsafe = False
            self.has_taken_off = False

    def _hold_here(self, est: Odometry) -> None:
        self._target = np.array(est.position, dtype=float)
        self._yaw = yaw_of_quat(est.orientation)

    def _sp_fresh(self, t_us: int) -> bool:
        return self._sp_t_us is not None and t_us - self._sp_t_us <= self._timeout_us

    def handle_setpoint(self, sp: TrajectorySetpoint) -> bool:
        """Store a companion set-point; invalid ones are refused (``reason`` says why)."""
        problem = setpoint_problem(sp)
        if problem:
            self.reason = f"set-point rejected: {problem}"
            return False
        self._sp, self._sp_t_us = sp, sp.t_us
        return True

    def handle_battery(self, battery: BatteryState) -> None:
        """Store the latest battery state; the low-battery failsafe acts at the next ``advance``."""
        self.battery = battery
        if not self.battery_low and (battery.empty or battery.percentage < self.params.low_battery_fraction):
            self.battery_low = True

    def _battery_text(self) -> str:
        b = self.battery
        if b is not None and b.empty:
            return "battery empty"
        pct = f"{b.percentage:.1%}" if b is not None else "?"
        return f"low battery ({pct} < {self.params.low_battery_fraction:.0%})"

    def _reject(self, kind: CommandKind, why: str) -> bool:
        self.reason = f"{kind.value} rejected: {why}"
        return False

    def handle_command(self, cmd: VehicleCommand, estimate: Odometry | None, landed: bool) -> bool:
        """Apply a command at ``cmd.t_us``; returns whether it was accepted (``reason`` says why not)."""
        t, k, mode = cmd.t_us, cmd.kind, self.mode
        self._now_us = max(self._now_us, t)
        self.landed = landed
        if self.battery_low and k not in (CommandKind.LAND, CommandKind.DISARM):
            return self._reject(k, self._battery_text())
        if k is CommandKind.ARM:
            if self.armed:
                return self._reject(k, "already armed")
            if not landed:
                return self._reject(k, "not landed")
            if estimate is None:
                return self._reject(k, "no healthy state estimate")
            self.home = np.array(estimate.position, dtype=float)
            self._set_mode(FlightMode.ARMED, t, "armed")
            return True
        if not self.armed:
            return self._reject(k, "already disarmed" if k is CommandKind.DISARM else "not armed")
        if k is CommandKind.DISARM:
            if mode in _AIRBORNE and not landed:
                return self._reject(k, f"airborne in {mode.value}: land first")
            self._set_mode(FlightMode.DISARMED, t, "disarmed by command")
            return True
        if k is CommandKind.TAKEOFF:
            if mode is not FlightMode.ARMED:
                return self._reject(k, f"only from armed on the ground, mode is {mode.value}")
            alt = self.params.takeoff_altitude_m if math.isnan(cmd.param) else float(cmd.param)
            if not (math.isfinite(alt) and 0.0 < alt <= self.params.max_takeoff_altitude_m):
                return self._reject(k, f"altitude must be in (0, {self.params.max_takeoff_altitude_m}] m, got {alt}")
            if estimate is None:
                return self._reject(k, "no healthy state estimate")
            self._hold_here(estimate)
            self._takeoff_z0 = float(self._target[2])
            self._target[2] += alt
            self._set_mode(FlightMode.TAKEOFF, t, f"taking off to {alt:.2f} m")
            return True
        if k is CommandKind.OFFBOARD:
            if not self._sp_fresh(t):
                return self._reject(k, "no offboard set-point stream (send set-points first)")
            self.failsafe = False
            self._set_mode(FlightMode.OFFBOARD, t, "offboard")
            return True
        # HOLD and LAND need the vehicle in the air.
        if mode not in _AIRBORNE:
            return self._reject(k, "on the ground: take off first")
        if estimate is None:
            return self._reject(k, "no healthy state estimate")
        if k is CommandKind.HOLD:
            self._hold_here(estimate)
            self.failsafe = False
            self._set_mode(FlightMode.HOLD, t, "hold")
            return True
        if k is CommandKind.LAND:
            if mode is not FlightMode.LAND:
                self._hold_here(estimate)
                self._set_mode(FlightMode.LAND, t, "landing")
            return True
        return self._reject(k, "unknown command")

    def update(self, t_us: int, estimate: Odometry | None, landed: bool) -> TrajectorySetpoint | None:
        """Advance the state machine to ``t_us`` and return the set-point for the position controller."""
        return self.setpoint(t_us) if self.advance(t_us, estimate, landed) else None

    def advance(self, t_us: int, estimate: Odometry | None, landed: bool) -> bool:
        """The state-machine half of ``update``: True when the mode asks for a set-point (``setpoint``).

        The flight controller advances the commander at every rate-loop step but builds the set-point
        message only when its position loop runs.
        """
        self._now_us = t_us
        self.landed = landed
        mode = self.mode
        if mode is FlightMode.DISARMED:
            return False
        if mode is FlightMode.ARMED:
            if self._preflight_us is not None and t_us - self._mode_t_us > self._preflight_us:
                self._set_mode(FlightMode.DISARMED, t_us, "auto-disarm: no take-off")
            return False
        if not landed:
            self.has_taken_off = True
        elif self.has_taken_off and mode is not FlightMode.TAKEOFF:
            self._set_mode(FlightMode.DISARMED, t_us, "landed: auto-disarm")
            return False
        if self.battery_low and mode is not FlightMode.LAND:
            if mode is FlightMode.TAKEOFF and landed and not self.has_taken_off:
                self._set_mode(FlightMode.DISARMED, t_us, f"failsafe: {self._battery_text()} → take-off aborted")
                return False
            if estimate is not None:  # (without an estimate: at the first step that has one)
                self._hold_here(estimate)
                self.failsafe, self._failsafe_t_us = True, t_us
                self._set_mode(FlightMode.LAND, t_us, f"failsafe: {self._battery_text()} → land")
                return True
        if mode is FlightMode.OFFBOARD and not self._sp_fresh(t_us):
            if estimate is None:
                return True  # keep following the last set-point
            self._hold_here(estimate)
            self.failsafe, self._failsafe_t_us = True, t_us
            self._set_mode(FlightMode.HOLD, t_us, "failsafe: offboard set-points lost → hold")
            mode = self.mode
        if mode is FlightMode.HOLD and self.failsafe:
            if self._sp_fresh(t_us) and self._sp_t_us is not None and self._sp_t_us > self._failsafe_t_us:
                self.failsafe = False
                self._set_mode(FlightMode.OFFBOARD, t_us, "offboard set-points regained")
                return True
            if t_us - self._failsafe_t_us > self._failsafe_hold_us:
                self._set_mode(FlightMode.LAND, t_us, "failsafe: no set-points → land")
        if (
            self.mode is FlightMode.TAKEOFF
            and estimate is not None
            and estimate.position[2] >= self._target[2] - self.params.takeoff_acceptance_m
        ):
            self._set_mode(FlightMode.HOLD, t_us, "take-off complete: hold")
        return True

    def setpoint(self, t_us: int) -> TrajectorySetpoint | None:
        """The set-point of the current mode at ``t_us`` (None on the ground)."""
        mode, tgt, p = self.mode, self._target, self.params
        if mode is FlightMode.OFFBOARD:
            return self._sp
        if mode is FlightMode.HOLD:
            return TrajectorySetpoint(t_us, position=tgt.copy(), yaw=self._yaw)
        if mode is FlightMode.LAND:
            return TrajectorySetpoint(
                t_us,
                position=(tgt[0], tgt[1], math.nan),
                velocity=(math.nan, math.nan, -p.land_speed_m_s),
                yaw=self._yaw,
            )
        if mode is not FlightMode.TAKEOFF:
            return None
        # TAKEOFF: position ramp at the take-off speed with velocity feed-forward.
        elapsed = (t_us - self._mode_t_us) * 1e-6
        z = self._takeoff_z0 + p.takeoff_speed_m_s * elapsed
        ramping = z < tgt[2]
        return TrajectorySetpoint(
            t_us,
            position=(tgt[0], tgt[1], min(z, tgt[2])),
            velocity=(0.0, 0.0, p.takeoff_speed_m_s if ramping else 0.0),
            yaw=self._yaw,
        )
