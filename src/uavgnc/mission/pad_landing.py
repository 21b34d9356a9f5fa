"""Landing on a known pad and taking off again from it: companion sub-programs of the LDC missions (§4.2.2, §4.3.4).

``PadLanding`` flies the vision landing of thesis Fig. 4.13 with the tracking of §4.3.4 (the maths is
``uavgnc.landing.pad_landing``): from wherever the mission hands over (in the air, in HOLD or OFFBOARD) it climbs
to the flight altitude, flies to the pad's known position (a trapezoidal path, ``guidance.trajectory``, straight
or along the ``route_xy`` the mission planned), aligns over the pad's ArUco with the PI on the marker position
keeping the flight altitude, descends with the PI still on the tracked pad (the marker's last estimate held when
it fills the image near the ground), and after the touchdown disarms (the commander auto-disarms when its land
detector sees the landing in OFFBOARD; ``DISARM`` is sent if it does not, ``LAND`` if the companion sees the
vehicle stopped at the pad height before the flight controller does). It then reports ``done``, or ``failed``
with a ``reason`` (marker not seen, alignment not reached, too many aborted descents, no touchdown) while
holding a hover where it gave up. ``Relaunch`` re-arms and takes off from the pad (``mission.launch.Launch``).

Both are companion programs (``step(CompanionInputs) → CompanionOutputs``, ``finished``) meant to run inside a
mission state machine that is itself the inner program of ``mission.localization.MapFrameFlight``: they see
map-frame odometry, and the marker detections on their ``subscriptions`` topics. Topic names and camera
extrinsics are constructor arguments (this layer never imports the simulator): the harness gives
``SensorRig.detections_topic("down", "markers")`` and ``camera_extrinsics(vehicle)``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from uavgnc.core.clock import us_to_seconds
from uavgnc.core.detections import MarkerDetection
from uavgnc.core.messages import CommandKind, FlightMode, Odometry, TrajectorySetpoint, VehicleCommand, VehicleStatus
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.rotations import yaw_of_quat
from uavgnc.core.transforms import Transform
from uavgnc.guidance.trajectory import PathTrajectory, TrapezoidLimits
from uavgnc.landing.pad_landing import (
    DescentParams,
    MarkerPI,
    MarkerPIParams,
    PadTracker,
    PadTrackerParams,
    TouchdownDetector,
    TouchdownParams,
    descent_setpoint,
    marker_covariance_in_map,
    pad_centre_in_map,
)
from uavgnc.mission.companion import CompanionInputs, CompanionOutputs
from uavgnc.mission.launch import Launch
from uavgnc.mission.localization import OdometryHistory


@dataclass(frozen=True)
class LandingPad:
    """A pad of the briefing: centre ``(x_m, y_m)`` [m] in ``map``, top surface height ``top_z_m`` [m] (0 on the
    floor, the box height on a box), ArUco ``marker_id``, marker side ``marker_size_m`` [m], pad side ``size_m``
    [m] (LDC 2021: 1 m cyan squares with a 0.5 m marker, ARENAS.md)."""

    x_m: float
    y_m: float
    top_z_m: float
    marker_id: int
    marker_size_m: float = 0.5
    size_m: float = 1.0

    def __post_init__(self) -> None:
        check_positive("LandingPad", marker_size_m=self.marker_size_m, size_m=self.size_m)
        check_non_negative("LandingPad", top_z_m=self.top_z_m)
        if not (math.isfinite(self.x_m) and math.isfinite(self.y_m)):
            raise ValueError(f"LandingPad centre must be finite, got ({self.x_m!r}, {self.y_m!r})")

    @property
    def centre_m(self) -> np.ndarray:
        """The marker centre in ``map`` [m] (on the pad's top surface)."""
        return np.array([self.x_m, self.y_m, self.top_z_m])


@dataclass(frozen=True)
class PadLandingParams:
    """Approach, alignment and landing settings (maths parameters in their own dataclasses)."""

    approach_speed_m_s: float = unit("m/s", 0.8, "cruise speed of the approach path")
    approach_accel_m_s2: float = unit("m/s^2", 0.5, "acceleration and deceleration of the approach path")
    min_align_height_m: float = unit("m", 0.7, "flight altitude at least this above the pad top (the down "
                                     "camera sees the whole 0.5 m marker from ≥ 0.55 m)")
    align_tolerance_m: float = unit("m", 0.05, "|e_cam| below this counts as aligned")
    align_speed_m_s: float = unit("m/s", 0.1, "horizontal speed below this counts as aligned")
    align_hold_s: float = unit("s", 1.0, "aligned this long → descend")
    align_timeout_s: float = unit("s", 15.0, "alignment time limit (then descend if within the coarse tolerance)")
    align_coarse_m: float = unit("m", 0.15, "|e_cam| accepted at the alignment time limit")
    min_detections: int = unit("", 5, "accepted detections of the pad's marker before the alignment can end")
    fresh_s: float = unit("s", 0.5, "a detection this recent counts as seeing the marker")
    abort_error_m: float = unit("m", 0.25, "|e_cam| above this in the descent aborts it (back to the alignment)")
    abort_min_height_m: float = unit("m", 0.5, "no abort below this height above the touchdown height")
    max_aborts: int = unit("", 2, "aborted descents before the landing fails")
    landing_timeout_s: float = unit("s", 30.0, "from the descent start to the disarm")
    disarm_retry_s: float = unit("s", 0.5, "period of DISARM requests once landed")
    pi: MarkerPIParams = field(default_factory=MarkerPIParams)
    tracker: PadTrackerParams = field(default_factory=PadTrackerParams)
    descent: DescentParams = field(default_factory=DescentParams)
    touchdown: TouchdownParams = field(default_factory=TouchdownParams)

    def __post_init__(self) -> None:
        check_positive("PadLandingParams", approach_speed_m_s=self.approach_speed_m_s,
                       approach_accel_m_s2=self.approach_accel_m_s2, min_align_height_m=self.min_align_height_m,
                       align_tolerance_m=self.align_tolerance_m, align_speed_m_s=self.align_speed_m_s,
                       align_timeout_s=self.align_timeout_s, fresh_s=self.fresh_s, abort_error_m=self.abort_error_m,
                       landing_timeout_s=self.landing_timeout_s, disarm_retry_s=self.disarm_retry_s)
        check_non_negative("PadLandingParams", align_hold_s=self.align_hold_s, min_detections=self.min_detections,
                           abort_min_height_m=self.abort_min_height_m, max_aborts=self.max_aborts)
        if self.align_coarse_m < self.align_tolerance_m:
            raise ValueError("PadLandingParams.align_coarse_m must be >= align_tolerance_m, "
                             f"got {self.align_coarse_m!r}")


class Stage(enum.Enum):
    APPROACH = "approach"
    ALIGN = "align"
    DESCEND = "descend"
    LANDED = "landed"
    DONE = "done"
    FAILED = "failed"


@dataclass
class PadLandingReport:
    """What a ``PadLanding`` did (the companion's view; the referee judges the landing on the ground truth).

    ``align_error_m`` / ``touchdown_error_m``: ``p̂_pad − p_MB`` (x, y) [m] when the descent started / at the
    touchdown; ``touchdown``: ``"landed"`` (flight controller) or ``"stalled"`` (companion, then LAND sent).
    """

    outcome: str = ""  # "done" or "failed"
    reason: str = ""
    detections_used: int = 0
    detections_rejected: int = 0
    detections_unmatched: int = 0  # no odometry of their capture time
    aborts: int = 0
    align_error_m: tuple[float, float] = (math.nan, math.nan)
    touchdown_error_m: tuple[float, float] = (math.nan, math.nan)
    touchdown: str = ""
    descent_start_us: int | None = None
    touchdown_us: int | None = None


class PadLanding:
    """Fly to ``pad``, align on its marker, descend, land and disarm (see the module docstring).

    Args:
        pad: the pad (known position and marker).
        flight_altitude_m: approach and alignment altitude in ``map`` [m]; at least ``pad.top_z_m +
            params.min_align_height_m`` (ValueError otherwise).
        marker_topics: topics of the marker detections to use (the down camera's).
        cameras: optical ``frame_id`` → ``T_BC`` [m, (w, x, y, z)]; detections of other frames are ignored.
        rest_height_m: height of the body origin above the surface when resting on the gear [m] (the
            airframe's ``−foot_bottom_z``): the touchdown height is ``pad.top_z_m + rest_height_m``.
        params: settings.
        route_xy: optional intermediate ``(x, y)`` [m] waypoints of the approach at the flight altitude (e.g.
            a path the mission planned around the boxes); default: straight to the pad.
    """

    def __init__(self, pad: LandingPad, flight_altitude_m: float, marker_topics: Sequence[str],
                 cameras: Mapping[str, Transform], rest_height_m: float, params: PadLandingParams | None = None,
                 route_xy: Sequence[Sequence[float]] = ()) -> None:
        self.params = p = params or PadLandingParams()
        check_positive("PadLanding", flight_altitude_m=flight_altitude_m, rest_height_m=rest_height_m)
        if flight_altitude_m < pad.top_z_m + p.min_align_height_m:
            raise ValueError(f"PadLanding.flight_altitude_m must be >= the pad top {pad.top_z_m} m + "
                             f"{p.min_align_height_m} m, got {flight_altitude_m!r}")
        self.pad = pad
        self.flight_altitude_m = float(flight_altitude_m)
        self.subscriptions = tuple(marker_topics)
        self.cameras = dict(cameras)
        self.z_touch_m = pad.top_z_m + float(rest_height_m)
        self.route_xy = np.asarray(route_xy, dtype=float).reshape(-1, 2)
        self.tracker = PadTracker(p.tracker, pad.centre_m)
        self.pi = MarkerPI(p.pi)
        self.touchdown = TouchdownDetector(p.touchdown)
        self.history = OdometryHistory()
        self.report = PadLandingReport()
        self.stage: Stage | None = None
        self._yaw = 0.0
        self._path: PathTrajectory | None = None
        self._t0_us = 0  # start of the current stage
        self._last_us: int | None = None
        self._aligned_s = 0.0
        self._hold = np.zeros(3)
        self._land_sent = False
        self._disarm_us: int | None = None

    # --- Companion / sub-program contract ------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.stage is Stage.DONE

    @property
    def failed(self) -> bool:
        return self.stage is Stage.FAILED

    @property
    def finished(self) -> bool:
        return self.done or self.failed

    @property
    def reason(self) -> str:
        return self.report.reason

    def step(self, inputs: CompanionInputs) -> CompanionOutputs:
        t, status, odom = inputs.t_us, inputs.status, inputs.odometry
        if status is None or odom is None:
            return CompanionOutputs()
        self.history.add(odom)
        self._fuse(inputs.messages)
        dt = 0.0 if self._last_us is None else us_to_seconds(t - self._last_us)
        self._last_us = t
        if self.stage is None:
            return self._enter(t, status, odom)
        if self.stage is Stage.DONE:
            return CompanionOutputs()
        if self.stage is Stage.FAILED:
            return CompanionOutputs(setpoint=self._sp(t, self._hold)) if status.armed else CompanionOutputs()
        if self.stage is Stage.LANDED or (self.stage is Stage.DESCEND and not status.armed):
            return self._landed(t, status, odom)
        if not status.armed:
            return self._fail(t, np.asarray(odom.position, dtype=float),
                              f"disarmed in {self.stage.value}: {status.reason}")
        if self.stage is Stage.APPROACH:
            return self._approach(t)
        if self.stage is Stage.ALIGN:
            return self._align(t, dt, odom)
        return self._descend(t, dt, status, odom)

    # --- stages ----------------------------------------------------------------------------------------------
    def _enter(self, t: int, status: VehicleStatus, odom: Odometry) -> CompanionOutputs:
        here = np.array(odom.position, dtype=float)
        if not status.armed or status.landed:
            return self._fail(t, here, "not airborne: take off first (Relaunch)")
        self._yaw = yaw_of_quat(odom.orientation)
        cruise = max(float(here[2]), self.flight_altitude_m)
        pad_xy = (self.pad.x_m, self.pad.y_m)
        path = np.vstack([here, [here[0], here[1], cruise],
                          np.column_stack([self.route_xy, np.full(len(self.route_xy), cruise)]),
                          [*pad_xy, cruise], [*pad_xy, self.flight_altitude_m]])
        p = self.params
        self._path = PathTrajectory(path, TrapezoidLimits(p.approach_speed_m_s, p.approach_accel_m_s2,
                                                          p.approach_accel_m_s2), self._yaw)
        self._set_stage(Stage.APPROACH, t)
        sp = self._sp(t, here)
        commands = () if status.mode is FlightMode.OFFBOARD else (VehicleCommand(t, CommandKind.OFFBOARD),)
        return CompanionOutputs(commands, sp)

    def _approach(self, t: int) -> CompanionOutputs:
        assert self._path is not None
        tau = us_to_seconds(t - self._t0_us)
        if tau >= self._path.duration:
            self._set_stage(Stage.ALIGN, t)
            self.pi.reset()
            return CompanionOutputs(setpoint=self._sp(t, self._align_target(self.flight_altitude_m)))
        s = self._path.sample(tau)
        return CompanionOutputs(setpoint=self._sp(t, s.position[0], s.velocity[0], s.acceleration[0]))

    def _align(self, t: int, dt: float, odom: Odometry) -> CompanionOutputs:
        p = self.params
        e = self._control(dt, odom)
        speed = float(np.linalg.norm(odom.velocity_world[:2]))
        err = float(np.linalg.norm(e)) if e is not None else math.inf
        seeing = self._seeing(t) and self.tracker.accepted >= p.min_detections
        self._aligned_s = self._aligned_s + dt if seeing and err < p.align_tolerance_m and \
            speed < p.align_speed_m_s else 0.0
        waited = us_to_seconds(t - self._t0_us)
        if self._aligned_s >= p.align_hold_s or (waited >= p.align_timeout_s and seeing and err < p.align_coarse_m):
            return self._start_descent(t, odom, e)
        if waited >= p.align_timeout_s:
            why = f"marker {self.pad.marker_id} not seen" if not self.tracker.initialised else \
                f"alignment not reached in {p.align_timeout_s:.0f} s (|e_cam| = {err:.2f} m)"
            return self._fail(t, np.array([*odom.position[:2], self.flight_altitude_m]), why)
        return CompanionOutputs(setpoint=self._sp(t, self._align_target(self.flight_altitude_m)))

    def _start_descent(self, t: int, odom: Odometry, e: np.ndarray | None) -> CompanionOutputs:
        if e is not None:
            self.report.align_error_m = (float(e[0]), float(e[1]))
        if self.report.descent_start_us is None:
            self.report.descent_start_us = t
        self._set_stage(Stage.DESCEND, t)
        self.touchdown.reset()
        z, vz = descent_setpoint(0.0, self.flight_altitude_m, self.z_touch_m, self.params.descent)
        return CompanionOutputs(setpoint=self._sp(t, self._align_target(z), np.array([0.0, 0.0, vz])))

    def _descend(self, t: int, dt: float, status: VehicleStatus, odom: Odometry) -> CompanionOutputs:
        p = self.params
        e = self._control(dt, odom)
        z_est = float(odom.position[2])
        height = z_est - self.z_touch_m
        if e is not None and float(np.linalg.norm(e)) > p.abort_error_m and height > p.abort_min_height_m:
            self.report.aborts += 1
            if self.report.aborts > p.max_aborts:
                return self._fail(t, np.array([*odom.position[:2], self.flight_altitude_m]),
                                  f"{self.report.aborts} descents aborted (|e_cam| = {np.linalg.norm(e):.2f} m)")
            self._set_stage(Stage.ALIGN, t)
            return CompanionOutputs(setpoint=self._sp(t, self._align_target(self.flight_altitude_m)))
        start_us = self.report.descent_start_us if self.report.descent_start_us is not None else t
        if us_to_seconds(t - start_us) > p.landing_timeout_s:
            return self._fail(t, np.array([*odom.position[:2], max(z_est, self.z_touch_m + 0.5)]),
                              f"no touchdown within {p.landing_timeout_s:.0f} s")
        touch = self.touchdown.update(dt, status.landed, z_est, float(odom.velocity_world[2]), self.z_touch_m)
        commands: tuple[VehicleCommand, ...] = ()
        if touch == "stalled" and not self._land_sent:  # stopped on the pad, not yet seen by the FCU: let it land
            self._land_sent = True
            self.report.touchdown = "stalled"
            commands = (VehicleCommand(t, CommandKind.LAND),)
        if touch == "landed":
            self._touched(t, odom, e, "landed")
            return self._landed(t, status, odom)
        z, vz = descent_setpoint(us_to_seconds(t - self._t0_us), self.flight_altitude_m, self.z_touch_m, p.descent)
        return CompanionOutputs(commands, self._sp(t, self._align_target(z), np.array([0.0, 0.0, vz])))

    def _landed(self, t: int, status: VehicleStatus, odom: Odometry) -> CompanionOutputs:
        if self.stage is not Stage.LANDED:
            self._touched(t, odom, self._error(odom), self.report.touchdown or "landed")
        if not status.armed:
            self.stage = Stage.DONE
            self.report.outcome = "done"
            self.report.reason = f"landed on pad {self.pad.marker_id} and disarmed"
            self._sync_counts()
            return CompanionOutputs()
        due = self._disarm_us is None or us_to_seconds(t - self._disarm_us) >= self.params.disarm_retry_s
        if due and status.landed:
            self._disarm_us = t
            return CompanionOutputs((VehicleCommand(t, CommandKind.DISARM),))
        return CompanionOutputs()

    # --- helpers ---------------------------------------------------------------------------------------------
    def _touched(self, t: int, odom: Odometry, e: np.ndarray | None, how: str) -> None:
        self.stage = Stage.LANDED
        self.report.touchdown_us = t
        self.report.touchdown = self.report.touchdown or how
        if e is not None:
            self.report.touchdown_error_m = (float(e[0]), float(e[1]))

    def _fuse(self, messages: Sequence[tuple[str, object]]) -> None:
        """Detections of the pad's marker on the subscribed topics → the tracker (at their capture time)."""
        topics = set(self.subscriptions)
        for topic, m in messages:
            if topic not in topics or not isinstance(m, MarkerDetection) or m.marker_id != self.pad.marker_id:
                continue
            T_BC = self.cameras.get(m.frame_id)
            if T_BC is None or m.pose is None:
                continue
            at = self.history.at(m.t_us)
            if at is None:
                self.report.detections_unmatched += 1
                continue
            y = pad_centre_in_map(m.pose.position, T_BC, at.position, at.orientation)
            R = marker_covariance_in_map(np.asarray(m.pose.covariance)[:3, :3], T_BC, at.orientation)
            self.tracker.update(m.t_us, y, R)
        self._sync_counts()

    def _sync_counts(self) -> None:
        self.report.detections_used = self.tracker.accepted
        self.report.detections_rejected = self.tracker.rejected

    def _seeing(self, t: int) -> bool:
        last = self.tracker.last_fix_us
        return last is not None and us_to_seconds(t - last) <= self.params.fresh_s

    def _error(self, odom: Odometry) -> np.ndarray | None:
        """``e_cam = p̂_pad − p_MB`` (x, y) [m], None before the marker was seen."""
        if not self.tracker.initialised:
            return None
        return self.tracker.position[:2] - np.asarray(odom.position[:2], dtype=float)

    def _control(self, dt: float, odom: Odometry) -> np.ndarray | None:
        """Update the PI with the current error (held track when the marker is out of view); returns ``e``."""
        e = self._error(odom)
        if e is not None:
            self.pi.update(e, dt)
        return e

    def _align_target(self, z: float) -> np.ndarray:
        """``p̃_Mi + p_cam`` at height ``z`` (Fig. 4.13)."""
        return np.array([self.pad.x_m + self.pi.output[0], self.pad.y_m + self.pi.output[1], z])

    def _set_stage(self, stage: Stage, t: int) -> None:
        self.stage, self._t0_us, self._aligned_s = stage, t, 0.0

    def _fail(self, t: int, hold: np.ndarray, why: str) -> CompanionOutputs:
        self.stage = Stage.FAILED
        self.report.outcome, self.report.reason = "failed", why
        self._hold = np.asarray(hold, dtype=float)
        self._sync_counts()
        return CompanionOutputs(setpoint=self._sp(t, self._hold))

    def _sp(self, t: int, position: np.ndarray, velocity: np.ndarray | None = None,
            acceleration: np.ndarray | None = None) -> TrajectorySetpoint:
        zero = np.zeros(3)
        return TrajectorySetpoint(t, position, zero if velocity is None else velocity,
                                  zero if acceleration is None else acceleration, self._yaw, 0.0)


class Relaunch:
    """Re-arm and take off ``altitude_m`` [m] above the pad the vehicle rests on (``Launch``), then report
    ``done`` once hovering settled in HOLD (the next program switches to OFFBOARD, as ``PadLanding`` does).

    It first waits ``delay_s`` [s] on the ground disarmed (the judges see the drone at rest on the pad);
    ``done`` at once if the vehicle is already airborne; ``failed`` when the ``Launch`` fails: not airborne
    ``timeout_s`` [s] after the wait (``reason`` carries the commander's last refusal), or a flight-controller
    failsafe.
    """

    subscriptions: tuple[str, ...] = ()

    def __init__(self, altitude_m: float, settled_speed_m_s: float = 0.1, timeout_s: float = 30.0,
                 delay_s: float = 0.0) -> None:
        check_positive("Relaunch", altitude_m=altitude_m, settled_speed_m_s=settled_speed_m_s, timeout_s=timeout_s)
        check_non_negative("Relaunch", delay_s=delay_s)
        self._launch = Launch(altitude_m, settled_speed_m_s, timeout_s)
        self.timeout_s = timeout_s
        self.delay_s = delay_s
        self._t0_us: int | None = None
        self.done = False
        self.failed = False
        self.reason = ""

    @property
    def finished(self) -> bool:
        return self.done or self.failed

    def step(self, inputs: CompanionInputs) -> CompanionOutputs:
        t, status, odom = inputs.t_us, inputs.status, inputs.odometry
        if self.finished or status is None or odom is None:
            return CompanionOutputs()
        if self._t0_us is None:
            self._t0_us = t
            if status.armed and not status.landed and status.mode is not FlightMode.TAKEOFF:
                self.done, self.reason = True, "already airborne"
                return CompanionOutputs()
        waited = us_to_seconds(t - self._t0_us)
        if waited < self.delay_s and not status.armed:
            return CompanionOutputs()
        commands = self._launch.step(t, status, odom)
        if commands is None:
            self.done, self.reason = True, "airborne"
            return CompanionOutputs()
        if self._launch.failed:
            self.failed, self.reason = True, self._launch.reason
        return CompanionOutputs(commands)
