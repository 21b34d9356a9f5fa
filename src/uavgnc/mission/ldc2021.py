"""The LDC 2021 mission (thesis §4.3, Fig. 4.17): the decision state machine of the second edition.

take-off → probabilistic exploration (Algorithm 2, ``mission.probabilistic_search``, on the onboard cameras'
marker detections and the ground station's PTZ reports) → tracking (the §5.2.5 target KF on the intruder's
marker, following it at the reading height until the reward string is read with confidence; the picture is
sent to the ground station) → sequence selection (``mission.sequencing``: the exact expected-score optimum
under the remaining battery) → landing sequence (``mission.pad_landing``: go to the pad, align on its
ArUco, land, disarm; re-arm and take off for the next) → end (disarmed on the last pad). Losing the intruder
for ``lost_timeout_s`` re-enters the exploration around its last sighting; a pad that cannot be reached or
landed on is skipped; a failsafe of the flight controller (low battery) or a lost localization (the map pose's
horizontal 1σ above ``loc_lost_sigma_m``) ends the mission with a landing where it is. Every transition is
published as a ``MissionState`` with its reason.

The program runs in ``map`` as the inner program of ``mission.localization.MapFrameFlight`` (the marker-map KF
corrects the VO drift). Everything it knows comes from ``Ldc2021Briefing`` (the arena file's known map and
pads, the round's take-off pad and collaborative ids, the PTZ's pose, the vehicle's cameras) and from its
messages; the regions, the intruder id and the rewards are found in flight.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from uavgnc.core.clock import us_to_seconds
from uavgnc.core.detections import MarkerDetection, TextReading
from uavgnc.core.known_map import KnownMap
from uavgnc.core.messages import CommandKind, FlightMode, Odometry, TrajectorySetpoint, VehicleCommand, VehicleStatus
from uavgnc.core.mission_messages import MissionState, PtzCommand, TargetSighting
from uavgnc.core.params import check_positive, unit
from uavgnc.core.rotations import IDENTITY_QUAT, yaw_of_quat
from uavgnc.core.transforms import Transform
from uavgnc.guidance.search import PlanningError
from uavgnc.guidance.trajectory import PathTrajectory, TrapezoidLimits
from uavgnc.mission.companion import CompanionInputs, CompanionOutputs
from uavgnc.mission.launch import LaunchedMission, LaunchParams, ProgramInputs
from uavgnc.mission.pad_landing import LandingPad, PadLanding, PadLandingParams, Relaunch
from uavgnc.mission.probabilistic_search import CameraFrame, ProbabilisticSearch, SearchCamera, ptz_pose
from uavgnc.mission.sequencing import (
    LandingSequence,
    TravelParams,
    best_sequence,
    pad_probabilities,
    rewards_from_string,
    travel_times,
)
from uavgnc.mission.tour import TourParams, WaypointTour
from uavgnc.nav.target_tracking import TargetTracker, TargetTrackerParams

MISSION_STATE_TOPIC = "/mission/state"
PICTURE_TOPIC = "/ground_station/picture"
_MAP_FIXED = "map_fixed"  # the tracker's "camera" for map-frame sightings (identity pose)


class State(enum.Enum):
    """The states of Fig. 4.17 (and the failsafe end)."""

    TAKEOFF = "takeoff"
    EXPLORATION = "probabilistic_exploration"
    TRACKING = "tracking"
    SEQUENCE = "sequence_selection"
    LANDING = "landing"
    RELAUNCH = "relaunch"
    END = "end"
    FAILSAFE = "failsafe"


@dataclass(frozen=True)
class Ldc2021Briefing:
    """What the team knows before the round and how its messages arrive.

    Attributes:
        known_map: obstacles with heights, pads (ArUco id → top centre), the take-off point.
        pads: ArUco id → the pad (the 1 m squares of the arena file).
        collaborative_ids: the two robot ids announced as collaborative.
        cameras: onboard optical ``frame_id`` → ``T_BC``.
        search_cameras: ``frame_id`` → Algorithm 2's view of each camera (onboard ones and ``ptz_optical``).
        marker_topics: onboard camera ``frame_id`` → its marker-detection topic.
        down_frame_id: the downward camera (pad landings, reading the reward).
        reading_topic: where the reward readings of the down camera's pictures arrive (``TextReading``).
        sighting_topic, ptz_frame_topic: the ground station's sightings and the PTZ pointing of each frame.
        battery_topic: the flight controller's ``BatteryState`` (None: the endurance is counted from take-off).
        ptz_position_m: the PTZ's optical centre [m].
        rest_height_m: body origin above the surface when resting on the gear [m].
        hover_endurance_s: flight time at hover on a full battery [s] (ROG-2: 1200 s, Table 2.4).
    """

    known_map: KnownMap
    pads: Mapping[int, LandingPad]
    collaborative_ids: tuple[int, int]
    cameras: Mapping[str, Transform]
    search_cameras: Mapping[str, SearchCamera]
    marker_topics: Mapping[str, str]
    down_frame_id: str
    reading_topic: str
    sighting_topic: str
    ptz_frame_topic: str
    battery_topic: str | None
    ptz_position_m: tuple[float, float, float]
    rest_height_m: float
    hover_endurance_s: float


@dataclass(frozen=True)
class Ldc2021Params:
    """The mission's own settings (this project's; the thesis gives the 1 m map and the flow of Fig. 4.17)."""

    altitude_m: float = unit("m", 1.5, "exploration altitude")
    reading_altitude_m: float = unit("m", 0.75, "altitude over the intruder while reading its string")
    v_max_m_s: float = unit("m/s", 0.8, "cruise speed of the exploration legs")
    a_max_m_s2: float = unit("m/s^2", 0.5, "acceleration of the legs")
    clearance_m: float = unit("m", 0.55, "obstacle inflation of the leg planner")
    search_period_s: float = unit("s", 0.2, "Algorithm 2 step")
    replan_min_s: float = unit("s", 2.0, "a new exploration waypoint replaces the leg at most this often")
    approach_m: float = unit("m", 1.2, "within this of the intruder the drone follows it directly")
    follow_speed_m_s: float = unit("m/s", 0.6, "largest speed of the following set-point")
    follow_stop_margin_m: float = unit("m", 0.3, "the following set-point stops this far before blocked cells "
                                       "(the drone's overshoot when it stops)")
    loc_lost_sigma_m: float = unit("m", 1.0, "localization lost (failsafe: land here) when the map pose's "
                                   "horizontal 1σ exceeds this: a pad's side (flights reach 0.54 m near the "
                                   "black wall and still land)")
    yaw_rate_rad_s: float = unit("rad/s", 0.8, "largest rate of the yaw set-point: a yaw step of 150° (a leg "
                                 "that starts backwards) saturates the mixer and tumbles the drone")
    lost_timeout_s: float = unit("s", 4.0, "intruder unseen this long → exploration around its last sighting")
    reading_confidence: float = unit("", 0.8, "a reading at least this confident is sent (else retaken)")
    reserve_s: float = unit("s", 90.0, "battery time kept unused by the sequence")
    landing_flight_margin_m: float = unit("m", 0.8, "alignment height above a pad's top")
    rest_on_pad_s: float = unit("s", 2.0, "disarmed on a pad this long before the next take-off")
    tracker: TargetTrackerParams = field(default_factory=lambda: TargetTrackerParams(
        accel_psd=0.2, max_coast_s=4.0, initial_velocity_sigma_m_s=0.3))  # ARENAS.md: the robots run ~0.3 m/s
    landing: PadLandingParams = field(default_factory=PadLandingParams)
    travel: TravelParams = field(default_factory=TravelParams)

    def __post_init__(self) -> None:
        check_positive("Ldc2021Params", altitude_m=self.altitude_m, reading_altitude_m=self.reading_altitude_m,
                       v_max_m_s=self.v_max_m_s, a_max_m_s2=self.a_max_m_s2, search_period_s=self.search_period_s,
                       lost_timeout_s=self.lost_timeout_s, follow_speed_m_s=self.follow_speed_m_s,
                       yaw_rate_rad_s=self.yaw_rate_rad_s, loc_lost_sigma_m=self.loc_lost_sigma_m)


def _horizontal_sigma(odom: Odometry | None) -> float:
    """The largest horizontal 1σ [m] of the map-frame pose (0 when the odometry carries no covariance)."""
    cov = None if odom is None else odom.pose_covariance
    if cov is None:
        return 0.0
    c = np.asarray(cov, float)[:2, :2]
    if not np.all(np.isfinite(c)):
        return math.inf
    return math.sqrt(max(float(np.linalg.eigvalsh(c)[-1]), 0.0))


_FOLLOW_DT_MAX_S = 0.1
"""Longest step [s] the following set-point integrates (a new tracking episode must not jump to the target)."""


class _Leg:
    """A planned leg on the known map flown with a trapezoid, yaw along the velocity (§4.3.4)."""

    def __init__(self, planner: WaypointTour, limits: TrapezoidLimits) -> None:
        self.planner, self.limits = planner, limits
        self.path: PathTrajectory | None = None
        self.start_us = 0
        self.goal = np.zeros(3)
        self.yaw = 0.0

    def start(self, t_us: int, here: np.ndarray, goal_xy: Sequence[float], altitude_m: float, yaw: float) -> bool:
        """Plan and start a leg; False when there is no path: the leg then holds ``here`` (and is done)."""
        try:
            path = self.planner.leg_path(here, goal_xy, altitude_m)
        except PlanningError:
            self.path, self.start_us, self.goal = None, t_us, np.asarray(here, dtype=float).copy()
            return False
        self.path = PathTrajectory(path, self.limits, yaw)
        self.start_us, self.goal, self.yaw = t_us, np.array([goal_xy[0], goal_xy[1], altitude_m]), yaw
        return True

    def done(self, t_us: int) -> bool:
        return self.path is None or us_to_seconds(t_us - self.start_us) >= self.path.duration

    def setpoint(self, t_us: int) -> TrajectorySetpoint:
        if self.path is None:
            return TrajectorySetpoint(t_us, self.goal, np.zeros(3), np.zeros(3), self.yaw)
        s = self.path.sample(min(us_to_seconds(t_us - self.start_us), self.path.duration))
        if float(np.linalg.norm(s.velocity[0][:2])) > 0.05:
            self.yaw = float(s.yaw[0])
        return TrajectorySetpoint(t_us, s.position[0], s.velocity[0], s.acceleration[0], self.yaw)


class Ldc2021Mission(LaunchedMission):
    """The LDC 2021 decision state machine (see the module docstring); its take-off is the launch of
    ``mission.launch.Launcher`` (a launch that fails is the failsafe end).

    ``report`` gathers what happened (transitions, the reading sent, the chosen sequence, the landings).
    """

    def __init__(self, briefing: Ldc2021Briefing, params: Ldc2021Params | None = None) -> None:
        self.b = b = briefing
        self.p = p = params or Ldc2021Params()
        kmap = b.known_map
        self.search = ProbabilisticSearch(kmap, b.search_cameras, b.collaborative_ids)
        self.P_initial = self.search.P.copy()
        self.P_found: np.ndarray | None = None
        self.tracker = TargetTracker(p.tracker, {**b.cameras, _MAP_FIXED: Transform(np.zeros(3), IDENTITY_QUAT)})
        tour = TourParams(altitude_m=p.altitude_m, clearance_m=p.clearance_m, v_max_m_s=p.v_max_m_s,
                          a_max_m_s2=p.a_max_m_s2)
        self._planner = WaypointTour(kmap, [kmap.start_m[:2]], tour)
        self._leg = _Leg(self._planner, TrapezoidLimits(p.v_max_m_s, p.a_max_m_s2, p.a_max_m_s2))
        above = max(0.5, p.altitude_m - kmap.start_m[2]) if kmap.start_m[2] < p.altitude_m - 0.5 else 0.7
        super().__init__(LaunchParams(above, 0.1))
        self.subscriptions = tuple(dict.fromkeys((*b.marker_topics.values(), b.reading_topic, b.sighting_topic,
                                                  b.ptz_frame_topic, *((b.battery_topic,) if b.battery_topic
                                                                       else ()))))
        self._topic_frame = {topic: fid for fid, topic in b.marker_topics.items()}
        self.state = State.TAKEOFF
        self._out: list[tuple[str, object]] = []
        self._readings: list[TextReading] = []
        self._pending_frames: dict[str, list[MarkerDetection]] = {fid: [] for fid in b.marker_topics}
        self._ptz_frames: list[PtzCommand] = []
        self._ptz_seen_t: set[int] = set()
        self._next_search_us = 0
        self._last_replan_us = -(10**12)
        self._waypoint: tuple[float, float] | None = None
        self._intruder_id: int | None = None
        self._last_fix_us: int | None = None
        self._hold = np.zeros(3)
        self._following = False
        self._landed_us = 0
        self._last_step_us: int | None = None
        self._yaw = 0.0
        self._battery: object | None = None
        self._takeoff_us: int | None = None
        self.reading: TextReading | None = None
        self.readings_retaken = 0
        self.sequence: LandingSequence | None = None
        self._queue: list[int] = []
        self._landing: PadLanding | None = None
        self._relaunch: Relaunch | None = None
        self.landings: list[dict[str, object]] = []
        self.transitions: list[MissionState] = []
        self.intruder_track: list[tuple[float, float, float]] = []  # (t_s, x, y) of the tracker
        self._fed_us: dict[str, int] = {}  # newest detection time fed to the tracker, per camera frame
        self._sent_yaw: tuple[int, float] | None = None  # (t_us, yaw [rad]) of the last set-point sent
        self.robot_sightings: list[tuple[float, int, float, float]] = []  # (t_s, id, x, y)

    # --- contract -------------------------------------------------------------------------------------------
    @property
    def done(self) -> bool:
        return self.state in (State.END, State.FAILSAFE)

    @property
    def phase(self) -> str:
        return self.state.value

    def _go(self, t_us: int, state: State, reason: str) -> None:
        msg = MissionState(t_us, state.value, self.state.value, reason)
        self.transitions.append(msg)
        self._out.append((MISSION_STATE_TOPIC, msg))
        self.state = state

    def step(self, inputs: CompanionInputs) -> CompanionOutputs:
        """The launcher's outputs, with the mission's messages of the step (transitions, the picture)."""
        self._out = []
        out = super().step(inputs)
        if self.launcher.failed and self.state is State.TAKEOFF:
            self._go(inputs.t_us, State.FAILSAFE, f"launch failed: {self.launcher.launch.reason}")
        return CompanionOutputs(out.commands, out.setpoint, out.transforms, out.vision,
                                (*out.messages, *self._out))

    def observe(self, inputs: CompanionInputs) -> None:
        self._readings = self._collect(inputs.messages)
        status = inputs.status
        if status is not None and inputs.odometry is not None and status.failsafe \
                and self.state not in (State.END, State.FAILSAFE):
            self._go(inputs.t_us, State.FAILSAFE, f"flight controller failsafe: {status.reason}")
        airborne = status is not None and status.armed and not status.landed
        if airborne and self.state not in (State.TAKEOFF, State.END, State.FAILSAFE) \
                and (sigma := _horizontal_sigma(inputs.odometry)) > self.p.loc_lost_sigma_m:
            self._go(inputs.t_us, State.FAILSAFE, f"localization lost: horizontal 1-sigma {sigma:.2f} m > "
                     f"{self.p.loc_lost_sigma_m:g} m; landing here")

    def begin(self, inputs: ProgramInputs) -> TrajectorySetpoint:
        t, odom = inputs.t_us, inputs.odometry
        self._takeoff_us = t
        self._yaw = yaw_of_quat(odom.orientation)
        self._hold = np.array(odom.position, float)
        self._go(t, State.EXPLORATION, "take-off done")
        return self._hold_sp(t)

    def fly(self, inputs: ProgramInputs) -> CompanionOutputs:
        out = self._step(inputs.t_us, inputs.status, inputs.odometry, self._readings,
                         CompanionInputs(inputs.t_us, inputs.odometry, inputs.status, inputs.messages))
        return self._slew_yaw(out, inputs.t_us, inputs.odometry)

    def _slew_yaw(self, out: CompanionOutputs, t: int, odom: Odometry) -> CompanionOutputs:
        """Limit the yaw set-point's rate to ``yaw_rate_rad_s`` (from the vehicle's yaw after a pause in the
        set-points, e.g. a landing)."""
        sp = out.setpoint
        if sp is None or not math.isfinite(sp.yaw):
            return out
        last = self._sent_yaw
        if last is None or us_to_seconds(t - last[0]) > 0.5:
            last = (t, yaw_of_quat(odom.orientation))
        lim = self.p.yaw_rate_rad_s * us_to_seconds(t - last[0])
        yaw = last[1] + min(max(math.remainder(sp.yaw - last[1], 2 * math.pi), -lim), lim)
        self._sent_yaw = (t, yaw)
        return dataclasses.replace(out, setpoint=dataclasses.replace(sp, yaw=yaw))

    # --- messages -------------------------------------------------------------------------------------------
    def _collect(self, messages: Sequence[tuple[str, object]]) -> list[TextReading]:
        readings = []
        b = self.b
        for topic, m in messages:
            if topic in self._topic_frame and isinstance(m, MarkerDetection):
                self._pending_frames[self._topic_frame[topic]].append(m)
            elif topic == b.reading_topic and isinstance(m, TextReading):
                readings.append(m)
            elif topic == b.sighting_topic and isinstance(m, TargetSighting):
                self._sighting(m)
            elif topic == b.ptz_frame_topic and isinstance(m, PtzCommand):
                self._ptz_frames.append(m)
            elif topic == b.battery_topic:
                self._battery = m
        return readings

    def _sighting(self, s: TargetSighting) -> None:
        self.robot_sightings.append((us_to_seconds(s.t_us), s.marker_id, float(s.position[0]), float(s.position[1])))
        self._ptz_seen_t.add(s.t_us)
        if s.marker_id in self.b.collaborative_ids:
            self.search.discount_area(s.position)
        elif self._intruder_id is None or s.marker_id == self._intruder_id:
            self._intruder_id = s.marker_id
            identity = Odometry(s.t_us, np.zeros(3), IDENTITY_QUAT, np.zeros(3), np.zeros(3))
            in_order = self.tracker.t_us is None or s.t_us >= self.tracker.t_us
            if in_order and self.tracker.update(s.t_us, s.position, _MAP_FIXED, identity, s.covariance).accepted:
                self._last_fix_us = s.t_us
                self.search.note_sighting(s.t_us, s.position)

    def _onboard_intruder(self, odom: Odometry) -> None:
        """Feed the tracker with the intruder's onboard detections (eq. 5.20–5.22)."""
        for frame_id, dets in self._pending_frames.items():
            fed_us = self._fed_us.get(frame_id, -1)
            for d in dets:
                if d.t_us <= fed_us:  # fed at an earlier step (exploration keeps its frames until its search)
                    continue
                if d.pose is None or d.marker_id in self.b.collaborative_ids or d.marker_id < 21 or d.marker_id > 26:
                    continue
                if self._intruder_id is None:
                    self._intruder_id = d.marker_id
                if d.marker_id != self._intruder_id:
                    continue
                if self.tracker.t_us is not None and d.t_us < self.tracker.t_us:
                    continue
                cov = np.asarray(d.pose.covariance)[:3, :3]
                res = self.tracker.update(d.t_us, d.pose.position, d.frame_id, odom,
                                          cov if np.all(np.isfinite(cov)) else None)
                if res.accepted:
                    self._last_fix_us = d.t_us
            if dets:
                self._fed_us[frame_id] = max(fed_us, max(d.t_us for d in dets))

    def _drop_frames(self) -> None:
        self._ptz_frames = []
        self._ptz_seen_t = set()
        for dets in self._pending_frames.values():
            dets.clear()

    def _search_frames(self) -> list[CameraFrame]:
        frames = [CameraFrame(fid, tuple(dets)) for fid, dets in self._pending_frames.items()]
        for cmd in self._ptz_frames:
            if cmd.t_us not in self._ptz_seen_t:  # a PTZ frame without robots: DiscountCameraFovs
                frames.append(CameraFrame("ptz_optical", (), T_BC=ptz_pose(self.b.ptz_position_m, cmd.pan_rad,
                                                                          cmd.tilt_rad), zoom=cmd.zoom))
        self._drop_frames()
        return frames

    # --- the machine ------------------------------------------------------------------------------------------
    def _step(self, t: int, status: VehicleStatus, odom: Odometry, readings: list[TextReading],
              inputs: CompanionInputs) -> CompanionOutputs:
        here = np.asarray(odom.position, float)
        if self.state in (State.EXPLORATION, State.TRACKING):
            self._onboard_intruder(odom)
        if self.state is not State.EXPLORATION:  # only exploration discounts with them: drop what was used
            self._drop_frames()
        if self.state is State.EXPLORATION:
            return self._explore(t, here, odom)
        if self.state is State.TRACKING:
            return self._track(t, here, readings)
        if self.state is State.SEQUENCE:
            return self._select(t, here, status)
        if self.state is State.LANDING:
            return self._land(t, inputs)
        if self.state is State.RELAUNCH:
            assert self._relaunch is not None
            if us_to_seconds(t - self._landed_us) < self.p.rest_on_pad_s:
                return CompanionOutputs()  # disarmed at rest on the pad: the judges see the landing
            out = self._relaunch.step(inputs)
            if self._relaunch.finished:
                return self._next_pad(t, here, "re-launched")
            return out
        if self.state is State.FAILSAFE and status.armed and status.mode is not FlightMode.LAND:
            return CompanionOutputs((VehicleCommand(t, CommandKind.LAND),))
        return CompanionOutputs()

    def _hold_sp(self, t: int) -> TrajectorySetpoint:
        return TrajectorySetpoint(t, self._hold, np.zeros(3), np.zeros(3), self._yaw)

    def _explore(self, t: int, here: np.ndarray, odom: Odometry) -> CompanionOutputs:
        if t >= self._next_search_us:
            self._next_search_us = t + round(self.p.search_period_s * 1e6)
            T_MB = Transform(here, np.asarray(odom.orientation, float))
            outcome = self.search.update(t, T_MB, self._search_frames())
            if outcome.intruder is not None and self._intruder_id is None:
                self._intruder_id = outcome.intruder.marker_id
            if self._last_fix_us is not None and us_to_seconds(t - self._last_fix_us) < self.p.lost_timeout_s:
                self.P_found = self.search.P.copy() if self.P_found is None else self.P_found
                self._go(t, State.TRACKING, f"intruder {self._intruder_id} seen")
                return self._track(t, here, [])
            wp = outcome.waypoint_xy
            due = us_to_seconds(t - self._last_replan_us) >= self.p.replan_min_s
            if (wp != self._waypoint and due) or self._leg.done(t):
                self._start_leg(t, here, wp, self.p.altitude_m)
        return CompanionOutputs(setpoint=self._leg.setpoint(t))

    def _start_leg(self, t: int, here: np.ndarray, goal_xy: Sequence[float], altitude: float) -> bool:
        self._waypoint = (float(goal_xy[0]), float(goal_xy[1]))
        self._last_replan_us = t
        ok = self._leg.start(t, here, goal_xy, altitude, self._yaw)
        if not ok:  # unreachable at this clearance: Algorithm 2 moves on once it is discounted
            self.search.discount_area(np.array([goal_xy[0], goal_xy[1], 0.0]), 0.5)
        return ok

    def _track(self, t: int, here: np.ndarray, readings: list[TextReading]) -> CompanionOutputs:
        p = self.p
        for r in readings:
            if r.marker_id not in (-1, self._intruder_id):
                continue
            if r.confident(p.reading_confidence, len(self.b.pads)):
                self.reading = r
                self._out.append((PICTURE_TOPIC, r))
                self._hold = here.copy()
                self._go(t, State.SEQUENCE, f"reward read '{r.text}' (confidence {r.min_confidence:.2f})")
                return CompanionOutputs(setpoint=self._hold_sp(t))
            self.readings_retaken += 1
        if self._last_fix_us is None or us_to_seconds(t - self._last_fix_us) > p.lost_timeout_s:
            last = self.search.last_sighting
            self.search.reenter(t, None if last is None else last[1][:2], None if last is None else last[0])
            self._last_fix_us = None
            self._go(t, State.EXPLORATION, "intruder lost")
            self._start_leg(t, here, self.search.best_waypoint(here), p.altitude_m)
            return CompanionOutputs(setpoint=self._leg.setpoint(t))
        # the track extrapolated to now without moving the filter's time: the cameras' detections arrive one
        # latency after their capture, and a filter predicted to now would drop every one of them as out of order
        ahead_s = max(0.0, us_to_seconds(t - self.tracker.t_us)) if self.tracker.t_us is not None else 0.0
        target = self.tracker.position + self.tracker.velocity * ahead_s
        self.intruder_track.append((us_to_seconds(t), float(target[0]), float(target[1])))
        far = float(np.linalg.norm(target[:2] - here[:2])) > p.approach_m
        # the follow set-point moves at most follow_speed × dt; dt capped so a new tracking episode starts still
        dt = min(us_to_seconds(t - self._last_step_us), _FOLLOW_DT_MAX_S) if self._last_step_us is not None else 0.0
        self._last_step_us = t
        if far:
            self._following = False
            if self._leg.done(t) or us_to_seconds(t - self._last_replan_us) >= p.replan_min_s:
                self._start_leg(t, here, target[:2], max(p.reading_altitude_m, min(here[2], p.altitude_m)))
            return CompanionOutputs(setpoint=self._leg.setpoint(t))
        if not self._following:  # hand over from the leg (from here when no leg was flown): no set-point jump
            self._following = True
            start = self._leg.setpoint(t).position if self._leg.path is not None else here
            self._hold = np.asarray(start, float).copy()
        # follow: the tracked position at the reading altitude, moving the set-point only through free cells
        goal = np.array([target[0], target[1], p.reading_altitude_m])
        step = goal - self._hold
        lim = p.follow_speed_m_s * dt
        n = float(np.linalg.norm(step))
        nxt = self._hold + (step if n <= lim else step * lim / n)
        occ = self._planner.occupancy_at(max(p.reading_altitude_m, float(nxt[2])))
        grid = self._planner.grid
        d_xy = nxt[:2] - self._hold[:2]
        n_xy = float(np.linalg.norm(d_xy))
        ahead = nxt[:2] + (d_xy / n_xy * p.follow_stop_margin_m if n_xy > 1e-9 else 0.0)
        free = all(grid.contains(c) and not occ[c] for c in (grid.cell_of(nxt[:2]), grid.cell_of(ahead)))
        v = np.zeros(3)  # feed-forward = the set-point's own motion: none when it is blocked (no overshoot)
        if free:
            if dt > 0.0:
                v[:2] = (nxt[:2] - self._hold[:2]) / dt
            self._hold = nxt
        return CompanionOutputs(setpoint=TrajectorySetpoint(t, self._hold.copy(), v, np.zeros(3), self._yaw))

    def _remaining_s(self, t: int) -> float:
        """Endurance left [s]: the battery's share × the hover endurance, or the hover endurance minus the time
        since take-off without a battery message."""
        pct = getattr(self._battery, "percentage", None)
        if pct is not None and math.isfinite(float(pct)):
            return float(pct) * self.b.hover_endurance_s
        flown = us_to_seconds(t - (self._takeoff_us or t))
        return max(0.0, self.b.hover_endurance_s - flown)

    def _select(self, t: int, here: np.ndarray, status: VehicleStatus) -> CompanionOutputs:
        assert self.reading is not None
        kmap = self.b.known_map
        pads = sorted(self.b.pads)
        travel = travel_times(kmap, pads, start_xyz=here, params=self.p.travel)
        rewards = rewards_from_string(self.reading.text)
        probs = pad_probabilities(kmap, pads)
        self.sequence = best_sequence(travel, rewards, probs, self._remaining_s(t), self.p.reserve_s)
        self._queue = list(self.sequence.order)
        self._go(t, State.LANDING if self._queue else State.END,
                 f"sequence {self._queue} expected {self.sequence.expected_score:.1f} points in "
                 f"{self.sequence.predicted_time_s:.0f} s")
        if not self._queue:
            return CompanionOutputs((VehicleCommand(t, CommandKind.LAND),))
        return self._begin_landing(t, here)

    def _begin_landing(self, t: int, here: np.ndarray) -> CompanionOutputs:
        pad_id = self._queue[0]
        pad = self.b.pads[pad_id]
        alt = max(self.p.altitude_m, pad.top_z_m + self.p.landing_flight_margin_m)
        try:
            route = self._planner.leg_path(here, (pad.x_m, pad.y_m), alt)[2:-1, :2]
        except PlanningError:
            self._queue.pop(0)
            self.landings.append({"pad": pad_id, "outcome": "skipped", "reason": "no path"})
            return self._next_pad(t, here, f"pad {pad_id} unreachable")
        self._landing = PadLanding(pad, alt, [self.b.marker_topics[self.b.down_frame_id]],
                                   {self.b.down_frame_id: self.b.cameras[self.b.down_frame_id]},
                                   self.b.rest_height_m, self.p.landing, route_xy=route)
        self._hold = here.copy()
        return CompanionOutputs(setpoint=self._hold_sp(t))

    def _land(self, t: int, inputs: CompanionInputs) -> CompanionOutputs:
        assert self._landing is not None
        topic = self.b.marker_topics[self.b.down_frame_id]
        msgs = tuple((tp, m) for tp, m in inputs.messages if tp == topic)
        out = self._landing.step(CompanionInputs(inputs.t_us, inputs.odometry, inputs.status, msgs))
        if self._landing.finished:
            pad_id = self._queue.pop(0)
            r = self._landing.report
            self.landings.append({"pad": pad_id, "outcome": r.outcome, "reason": r.reason,
                                  "touchdown_error_m": list(r.touchdown_error_m), "t_s": us_to_seconds(t)})
            here = np.asarray(inputs.odometry.position, float) if inputs.odometry is not None else self._hold
            if not self._queue:
                self._go(t, State.END, f"pad {pad_id} {r.outcome}: sequence complete")
                return out
            if self._landing.done or (inputs.status is not None and not inputs.status.armed):
                self._relaunch = Relaunch(max(0.7, self.p.altitude_m - self.b.pads[pad_id].top_z_m))
                self._landed_us = t
                self._go(t, State.RELAUNCH, f"pad {pad_id} {r.outcome}")
                return out
            return self._next_pad(t, here, f"pad {pad_id} failed: {r.reason}")
        return out

    def _next_pad(self, t: int, here: np.ndarray, reason: str) -> CompanionOutputs:
        if not self._queue:
            self._go(t, State.END, reason + "; no pad left")
            return CompanionOutputs((VehicleCommand(t, CommandKind.LAND),))
        if self.state is not State.LANDING:
            self._go(t, State.LANDING, reason + f"; next pad {self._queue[0]}")
        return self._begin_landing(t, here)
