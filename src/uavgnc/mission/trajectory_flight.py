"""Trajectory-following flight: a minimum-snap trajectory through waypoints, made flat-feasible and streamed
with its feed-forward (thesis §1.3.3, §5.1.4, Appendix D).

``TrajectoryFlight`` arms, takes off to ``altitude_m`` with the commander and, at the settled hover, plans
from where it is: a minimum-snap trajectory (``guidance.minsnap``) through the hover point and the given
waypoints, each segment timed by a rest-to-rest trapezoid under the nominal limits (eq. 4.34–4.36); the
differential-flatness map (``guidance.flatness``, eq. D.1–D.53) gives the thrust, torques, tilt and body rates
the trajectory needs, and a uniform time scaling slows it down until they are within the ``InputLimits``
(§5.1.4). It then switches to offboard and streams, at every step, the flat outputs as a
``TrajectorySetpoint``: position, velocity and acceleration feed-forward and yaw with its rate; at the end it
holds the last waypoint and finishes ``hold_after_s`` later.

Waypoints are in the frame of the flight controller's estimate (``map`` with the ground-truth estimator,
``odom`` with EKF2, §1.1.1); a fourth column is the heading [rad] at the waypoint (otherwise the take-off
heading is held).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.clock import us_to_seconds
from uavgnc.core.messages import TrajectorySetpoint
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.rotations import wrap_angle, yaw_of_quat
from uavgnc.guidance.flatness import FeasibilityReport, InputLimits, RigidBody, check_feasible, scale_to_feasible
from uavgnc.guidance.minsnap import MinSnapTrajectory, allocate_times, min_snap
from uavgnc.guidance.trajectory import TrapezoidLimits
from uavgnc.mission.companion import CompanionOutputs
from uavgnc.mission.launch import LaunchedMission, LaunchParams, ProgramInputs

Array = NDArray[np.float64]


@dataclass(frozen=True)
class FlatPlan:
    """A minimum-snap trajectory and how it was made feasible.

    Attributes:
        trajectory: the trajectory to fly (time-scaled), positions (and yaw) as the waypoints.
        time_scale: the uniform time scaling ``k >= 1`` applied to the nominal allocation (durations × k).
        nominal: feasibility of the nominal (unscaled) trajectory.
        feasibility: feasibility of ``trajectory`` (peaks of thrust [N], torques [N·m], tilt [rad], rates
            [rad/s]).
    """

    trajectory: MinSnapTrajectory
    time_scale: float
    nominal: FeasibilityReport
    feasibility: FeasibilityReport


def unwrap_yaw(waypoints: ArrayLike) -> Array:
    """Waypoints with their 4th column (yaw [rad]) unwrapped, so that each heading change is the short way
    round (no spurious full turn between ψ = π − ε and −π + ε); 3-column waypoints are returned as they are."""
    w = np.array(waypoints, dtype=float)
    if w.ndim == 2 and w.shape[1] >= 4:
        for i in range(1, len(w)):
            w[i, 3] = w[i - 1, 3] + wrap_angle(float(w[i, 3] - w[i - 1, 3]))
    return w


def plan_flat_trajectory(waypoints: ArrayLike, body: RigidBody, limits: InputLimits,
                         nominal_limits: TrapezoidLimits | None = None, yaw_rad: float = 0.0) -> FlatPlan:
    """Minimum-snap trajectory through ``waypoints`` ``(n, 3)`` or ``(n, 4)`` (x, y, z [m], yaw [rad]), timed
    by trapezoids under ``nominal_limits`` and slowed down to meet ``limits`` (``flatness.scale_to_feasible``);
    ``yaw_rad`` is the held heading of 3-column waypoints. Raises ``ValueError`` (bad waypoints, or no time
    scaling up to 100× is enough)."""
    w = unwrap_yaw(waypoints)
    if w.ndim != 2 or w.shape[1] not in (3, 4):
        raise ValueError(f"waypoints must be an (n, 3) or (n, 4) array, got shape {w.shape}")
    nominal_limits = nominal_limits or TrapezoidLimits()
    if w.shape[1] == 4:
        # time allocation on the path length only (the heading turns during the segment)
        trajectory = min_snap(w, durations=allocate_times(w[:, :3], nominal_limits))
    else:
        trajectory = min_snap(w, limits=nominal_limits)
    nominal = check_feasible(trajectory, body, limits, yaw_rad)
    scaled, k = scale_to_feasible(trajectory, body, limits, yaw_rad)
    return FlatPlan(scaled, k, nominal, check_feasible(scaled, body, limits, yaw_rad))


@dataclass(frozen=True)
class TrajectoryFlightParams:
    """Parameters of a trajectory-following flight.

    ``nominal`` times each segment before the feasibility scaling; ``limits`` are what the flatness map must
    keep the trajectory within (defaults: ``InputLimits()``; pass ``InputLimits.from_airframe(...)`` with the
    vehicle's geometry, or tighter values for a margin).
    """

    altitude_m: float = unit("m", 1.0, "take-off altitude above the floor")
    settled_speed_m_s: float = unit("m/s", 0.05, "speed below which the take-off hover counts as settled")
    nominal: TrapezoidLimits = field(default_factory=lambda: TrapezoidLimits(1.5, 1.5, 1.5),
                                     metadata={"doc": "time allocation of the segments (eq. 4.34–4.36)"})
    limits: InputLimits = field(default_factory=InputLimits,
                                metadata={"doc": "thrust, torque, tilt and rate limits (§5.1.4)"})
    hold_after_s: float = unit("s", 2.0, "hover at the last waypoint before finishing")

    def __post_init__(self) -> None:
        check_positive("TrajectoryFlightParams", altitude_m=self.altitude_m,
                       settled_speed_m_s=self.settled_speed_m_s)
        check_non_negative("TrajectoryFlightParams", hold_after_s=self.hold_after_s)


class _Stage(enum.Enum):
    TRACKING = "tracking"
    HOLDING = "holding"
    DONE = "done"


class TrajectoryFlight(LaunchedMission):
    """Fly a flat-feasible minimum-snap trajectory through ``waypoints`` (see the module docstring), launched
    by ``mission.launch.Launcher``; implements ``Companion``.

    Args:
        waypoints: ``(n, 3)`` or ``(n, 4)`` (x, y, z [m], yaw [rad]); the trajectory starts at the hover point
            reached after take-off, which is prepended.
        body: the vehicle's mass properties for the flatness map (its nominal model, as an airframe file gives).
        params: the flight's parameters.

    Attributes:
        plan: the ``FlatPlan`` made at the hover (None before); start_us / end_us: when the trajectory started
            and ended [µs]; error: why planning failed (then the vehicle holds where it is, and the flight
            finishes ``hold_after_s`` later).
    """

    def __init__(self, waypoints: ArrayLike, body: RigidBody, params: TrajectoryFlightParams | None = None) -> None:
        w = np.array(waypoints, dtype=float)
        if w.ndim != 2 or w.shape[1] not in (3, 4) or len(w) < 1 or not np.all(np.isfinite(w)):
            raise ValueError(f"waypoints must be a finite (n >= 1, 3 or 4) array, got shape {w.shape}")
        self.waypoints = w
        self.body = body
        self.params = params or TrajectoryFlightParams()
        super().__init__(LaunchParams(self.params.altitude_m, self.params.settled_speed_m_s))
        self._stage = _Stage.TRACKING
        self._yaw = 0.0
        self.plan: FlatPlan | None = None
        self.start_us: int | None = None
        self.end_us: int | None = None
        self.error: str | None = None
        self._hold = np.zeros(3)
        self._hold_yaw = 0.0

    @property
    def done(self) -> bool:
        return self._stage is _Stage.DONE

    @property
    def phase(self) -> str:
        return self._stage.value

    def _make_plan(self, position: Array, yaw: float) -> FlatPlan:
        w = self.waypoints
        start = np.concatenate([position, [yaw]]) if w.shape[1] == 4 else position
        return plan_flat_trajectory(np.vstack([start, w]), self.body, self.params.limits, self.params.nominal, yaw)

    def setpoint(self, t_us: int) -> TrajectorySetpoint:
        """The set-point of the planned trajectory at ``t_us`` (its flat outputs; the last waypoint after it)."""
        assert self.plan is not None and self.start_us is not None
        tr = self.plan.trajectory
        tau = min(us_to_seconds(t_us - self.start_us), tr.duration)
        p, v, a = (x[0] for x in tr.derivatives(tau, 2))
        if tr.dim >= 4:
            return TrajectorySetpoint(t_us, p[:3], v[:3], a[:3], wrap_angle(float(p[3])), float(v[3]))
        return TrajectorySetpoint(t_us, p, v, a, self._yaw, 0.0)

    def begin(self, inputs: ProgramInputs) -> TrajectorySetpoint:
        t, odom = inputs.t_us, inputs.odometry
        pos = np.array(odom.position, dtype=float)
        self._yaw = yaw_of_quat(odom.orientation)
        self._hold, self._hold_yaw = pos, self._yaw
        try:
            self.plan = self._make_plan(pos, self._yaw)
        except ValueError as exc:  # infeasible or bad waypoints: hold the hover, say why
            self.error = str(exc)
            self._stage = _Stage.HOLDING
            self.end_us = t
            return self._hold_setpoint(t)
        self.start_us = t
        self._stage = _Stage.TRACKING
        return self.setpoint(t)

    def fly(self, inputs: ProgramInputs) -> CompanionOutputs:
        t = inputs.t_us
        if self._stage is _Stage.TRACKING:
            assert self.plan is not None and self.start_us is not None
            sp = self.setpoint(t)
            if us_to_seconds(t - self.start_us) >= self.plan.trajectory.duration:
                self._stage = _Stage.HOLDING
                self.end_us = t
                self._hold, self._hold_yaw = np.array(sp.position), float(sp.yaw)
            return CompanionOutputs(setpoint=sp)
        if self._stage is _Stage.HOLDING and self.end_us is not None \
                and us_to_seconds(t - self.end_us) >= self.params.hold_after_s:
            self._stage = _Stage.DONE
        return CompanionOutputs(setpoint=self._hold_setpoint(t))

    def _hold_setpoint(self, t_us: int) -> TrajectorySetpoint:
        return TrajectorySetpoint(t_us, self._hold, np.zeros(3), np.zeros(3), self._hold_yaw, 0.0)
