"""Companions that fly reactively: VFH* on the TeraRanger Tower ring (thesis §4.2.3).

``VfhFlight`` arms, takes off to ``altitude_m``, switches to offboard and streams horizontal velocity set-points
from ``guidance.vfh.Vfh`` (fed with the tower's ``Range`` messages, received through ``subscriptions``) at a
held altitude and yaw, until the goal is reached; then it holds the goal position.

``PlannedFlight`` flies the local planner loop of §4.3.4 (``guidance.local_planner``, Algorithm 3) on a 2-D
grid at the flight altitude: it follows the planner's trapezoidal set-points. The planner's map is either the
sensor-built one (``mapping``: a ``mission.map_building.SensorMap`` fed with the ZED's point clouds, whose
OctoMap slice at the altitude band replaces the grid every ``map_period_s``) or the caller's ``map_updates``
at given times (a stand-in for it); either way an obstacle that appears on the path makes the vehicle stop and
re-plan. With ``yaw_along_path`` the vehicle heads along its set-point velocity, so that a forward camera
looks where it goes.
"""

from __future__ import annotations

import enum
import math
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavgnc.core.messages import Odometry, Range, TrajectorySetpoint
from uavgnc.core.params import check_positive, unit
from uavgnc.core.rotations import quat_to_rotmat, yaw_of_quat
from uavgnc.guidance.grids import GridSpec
from uavgnc.guidance.local_planner import LocalPlanner, LocalPlannerParams, LocalPlanOutput, PlannerStatus
from uavgnc.guidance.vfh import Vfh, VfhParams
from uavgnc.mission.companion import CompanionInputs, CompanionOutputs
from uavgnc.mission.launch import LaunchedMission, LaunchParams, ProgramInputs
from uavgnc.mission.map_building import MapSlice, SensorMap

#: Topic of the i-th TeraRanger Tower range finder (``sim.sensors.SensorTopics.tower(i)``; frame ``teraranger_<i>``).
TOWER_TOPIC = "/sensors/teraranger/range_{}"
_FRAME = re.compile(r"_(\d+)$")


@dataclass(frozen=True)
class ReactiveFlightParams:
    """Parameters of a reactive flight."""

    altitude_m: float = unit("m", 1.0, "take-off and flight altitude")
    n_beams: int = unit("", 8, "range finders of the tower (ROG-1: 8, every 45°)")
    settled_speed_m_s: float = unit("m/s", 0.1, "take-off hover counts as settled below this speed")
    yaw_along_path: bool = unit("", False, "PlannedFlight: yaw along the set-point velocity (else the take-off yaw)")

    def __post_init__(self) -> None:
        check_positive("ReactiveFlightParams", altitude_m=self.altitude_m, n_beams=self.n_beams)


class _Stage(enum.Enum):
    FLYING = "flying"
    ARRIVED = "arrived"


class _GoalFlight(LaunchedMission):
    """What both reactive flights share: the launch (``mission.launch.Launcher``), the hand-over at a held
    hover and yaw, the stage, and finishing ``hold_after_s`` after arrival."""

    def __init__(self, goal_xy: tuple[float, float], params: ReactiveFlightParams | None, hold_after_s: float) -> None:
        self.goal = np.asarray(goal_xy, float)
        self.params = params or ReactiveFlightParams()
        super().__init__(LaunchParams(self.params.altitude_m, self.params.settled_speed_m_s))
        self._stage = _Stage.FLYING
        self._yaw = 0.0
        self._t_us = 0
        self.hold_after_s = hold_after_s
        self.reached_at_us: int | None = None

    @property
    def done(self) -> bool:
        return self._stage is _Stage.ARRIVED and self._t_us - (self.reached_at_us or 0) > self.hold_after_s * 1e6

    @property
    def phase(self) -> str:
        return self._stage.value

    def begin(self, inputs: ProgramInputs) -> TrajectorySetpoint:
        self._yaw = yaw_of_quat(inputs.odometry.orientation)
        return TrajectorySetpoint(inputs.t_us, position=np.asarray(inputs.odometry.position, float), yaw=self._yaw)


class VfhFlight(_GoalFlight):
    """Fly to ``goal_xy`` [m] (``map``) with VFH*; implements ``Companion``.

    Attributes:
        reached_at_us: when the goal was reached (None before).
        blocked_steps: companion steps on which VFH* found no free direction (the vehicle held).
    """

    def __init__(self, goal_xy: tuple[float, float], params: ReactiveFlightParams | None = None,
                 vfh: VfhParams | None = None, hold_after_s: float = 1.0) -> None:
        super().__init__(goal_xy, params, hold_after_s)
        self.vfh = Vfh(vfh)
        self.subscriptions = tuple(TOWER_TOPIC.format(i) for i in range(self.params.n_beams))
        self._ranges = np.full(self.params.n_beams, np.nan)
        self._fresh = False  # ranges received at this step
        self.blocked_steps = 0

    def _collect(self, inputs: CompanionInputs) -> bool:
        fresh = False
        for _, msg in inputs.messages:
            if isinstance(msg, Range) and (m := _FRAME.search(msg.frame_id)) is not None:
                i = int(m.group(1))
                if 0 <= i < len(self._ranges):
                    self._ranges[i] = msg.range_m
                    fresh = True
        return fresh

    def observe(self, inputs: CompanionInputs) -> None:
        self._t_us = inputs.t_us
        self._fresh = self._collect(inputs)

    def fly(self, inputs: ProgramInputs) -> CompanionOutputs:
        t, odom = inputs.t_us, inputs.odometry
        pos = np.asarray(odom.position, float)
        yaw = yaw_of_quat(odom.orientation)
        if self._stage is _Stage.FLYING:
            if self._fresh:
                self.vfh.integrate((pos[0], pos[1], yaw), self._ranges)
            vel_w = _body_to_world_velocity(odom)
            out = self.vfh.steer(pos[:2], self.goal, vel_w[:2])
            if out.goal_reached:
                self._stage = _Stage.ARRIVED
                self.reached_at_us = t
            elif out.blocked:
                self.blocked_steps += 1
                return CompanionOutputs(setpoint=TrajectorySetpoint(
                    t, position=np.array([math.nan, math.nan, self.params.altitude_m]),
                    velocity=np.array([0.0, 0.0, math.nan]), yaw=self._yaw))
            else:
                v = out.velocity_m_s
                return CompanionOutputs(setpoint=TrajectorySetpoint(
                    t, position=np.array([math.nan, math.nan, self.params.altitude_m]),
                    velocity=np.array([v[0], v[1], math.nan]), yaw=self._yaw))
        goal = np.array([self.goal[0], self.goal[1], self.params.altitude_m])
        return CompanionOutputs(setpoint=TrajectorySetpoint(t, position=goal, yaw=self._yaw))


@dataclass(frozen=True)
class Replan:
    """A plan of ``PlannedFlight`` after its first one.

    Attributes:
        planned_us: when the new path was made [µs].
        invalid_us: when the previous path was found blocked (None: re-planned from a hold, e.g. NO_PATH).
        map_slice: the sensor map's slice in use when the path was found blocked (None with ``map_updates``).
        map_wall_s: wall time of giving the planner that map (inflation patch) [s].
        plan_wall_s: wall time of the planner's last A* [s].
    """

    planned_us: int
    invalid_us: int | None
    map_slice: MapSlice | None
    map_wall_s: float
    plan_wall_s: float

    @property
    def latency_s(self) -> float | None:
        """From the arrival of the newest cloud of the blocking slice to the new path [s] (sim time; None
        without a sensor map): waiting for the slice, stopping (§4.3.4) and planning."""
        if self.map_slice is None:
            return None
        return (self.planned_us - self.map_slice.last_arrival_us) / 1e6


class PlannedFlight(_GoalFlight):
    """Fly to ``goal_xy`` [m] with the local planner loop (Algorithm 3) on a 2-D grid; implements ``Companion``.

    Args:
        spec: the planner's 2-D grid (``map`` x-y).
        goal_xy: the goal [m].
        map_updates: ``(t_s, occupancy)`` pairs: from ``t_s`` seconds after the switch to offboard the planner's
            map is ``occupancy`` (True = occupied, not inflated; shape of ``spec``), in time order; the first
            one at 0 is the initial map (default: an empty map).
        params / planner: flight and Algorithm 3 parameters.
        rng: PickRandTarget's generator.
        mapping: the sensor-built map (instead of ``map_updates``): its clouds are subscribed to, each slice it
            makes replaces the planner's map; its prior is the initial map. Its spec must be ``spec``.

    Attributes:
        planner: the ``LocalPlanner``; statuses: the planner status of each step once flying.
        replan_log: the plans after the first one (``Replan``), with their latencies.
    """

    def __init__(self, spec: GridSpec, goal_xy: tuple[float, float],
                 map_updates: Sequence[tuple[float, np.ndarray]] = (), params: ReactiveFlightParams | None = None,
                 planner: LocalPlannerParams | None = None, rng: np.random.Generator | None = None,
                 hold_after_s: float = 1.0, mapping: SensorMap | None = None) -> None:
        super().__init__(goal_xy, params, hold_after_s)
        if mapping is not None and len(map_updates):
            raise ValueError("PlannedFlight takes either map_updates or a sensor map (mapping), not both")
        if mapping is not None and mapping.spec != spec:
            raise ValueError(f"PlannedFlight: the sensor map's grid {mapping.spec} differs from the planner's {spec}")
        self.planner = LocalPlanner(spec, planner, rng)
        self._updates = sorted(((float(t), np.asarray(m, bool)) for t, m in map_updates), key=lambda u: u[0])
        self.mapping = mapping
        self.subscriptions: tuple[str, ...] = (mapping.cloud_topic,) if mapping is not None else ()
        if mapping is not None:
            self.planner.set_occupancy(mapping.prior)
        self._t0_us = 0
        self.statuses: list[PlannerStatus] = []
        self.replan_log: list[Replan] = []
        self._slice: MapSlice | None = None  # the sensor map's slice in use
        self._map_wall_s = 0.0
        self._invalid: tuple[int, MapSlice | None, float] | None = None  # path found blocked: when, map, wall

    def _set_map(self, occupancy: np.ndarray) -> None:
        t0 = time.perf_counter()
        self.planner.set_occupancy(occupancy)
        self._map_wall_s = time.perf_counter() - t0

    def _map_step(self, inputs: CompanionInputs) -> None:
        """Sensor map: insert the step's clouds (from the ground up, before flying) and take a new slice."""
        if self.mapping is not None:
            new = self.mapping.step(inputs.t_us, inputs.odometry, inputs.messages)
            if new is not None:
                self._slice = new
                self._set_map(new.occupancy)

    def _apply_updates(self, tau_s: float) -> None:
        """``map_updates`` due ``tau_s`` seconds after the switch to offboard."""
        while self._updates and self._updates[0][0] <= tau_s:
            self._set_map(self._updates.pop(0)[1])

    def _record(self, t_us: int, before: PlannerStatus, replans_before: int, out: LocalPlanOutput) -> None:
        """Log the re-plans: a followed path found blocked at this step, stopped for or re-planned at once (the
        vehicle already slow), or a plan after such a stop."""
        following = before in (PlannerStatus.FOLLOWING, PlannerStatus.REACHED)
        replanned = out.replans > replans_before
        if following and (out.status is PlannerStatus.STOPPING or replanned):
            self._invalid = (t_us, self._slice, self._map_wall_s)
        if replanned and replans_before > 0:
            inv_us, inv_slice, wall = self._invalid if self._invalid is not None else (None, None, 0.0)
            self.replan_log.append(Replan(t_us, inv_us, inv_slice, wall, self.planner.last_plan_s))
        if replanned:
            self._invalid = None

    def observe(self, inputs: CompanionInputs) -> None:
        self._t_us = inputs.t_us
        self._map_step(inputs)

    def begin(self, inputs: ProgramInputs) -> TrajectorySetpoint:
        self._t0_us = inputs.t_us
        self._apply_updates(0.0)  # the initial map of map_updates
        self.planner.set_goal(self.goal)
        return super().begin(inputs)

    def fly(self, inputs: ProgramInputs) -> CompanionOutputs:
        t, odom = inputs.t_us, inputs.odometry
        pos = np.asarray(odom.position, float)
        z = self.params.altitude_m
        if self._stage is _Stage.FLYING:
            tau = (t - self._t0_us) / 1e6
            self._apply_updates(tau)
            vel = _body_to_world_velocity(odom)
            before, replans_before = self.planner.status, self.planner.replans
            out = self.planner.update(tau, pos[:2], vel[:2])
            self.statuses.append(out.status)
            self._record(t, before, replans_before, out)
            if out.status is PlannerStatus.REACHED:
                self._stage = _Stage.ARRIVED
                self.reached_at_us = t
                self.goal = np.asarray(out.goal, float)
            else:
                if self.params.yaw_along_path and math.hypot(out.velocity[0], out.velocity[1]) > _YAW_SPEED_M_S:
                    self._yaw = math.atan2(out.velocity[1], out.velocity[0])
                return CompanionOutputs(setpoint=TrajectorySetpoint(
                    t, position=np.array([out.position[0], out.position[1], z]),
                    velocity=np.array([out.velocity[0], out.velocity[1], 0.0]),
                    acceleration=np.array([out.acceleration[0], out.acceleration[1], 0.0]), yaw=self._yaw))
        return CompanionOutputs(setpoint=TrajectorySetpoint(t, position=np.array([*self.goal[:2], z]), yaw=self._yaw))


#: Below this set-point speed [m/s] the heading of ``yaw_along_path`` is held (no direction to follow).
_YAW_SPEED_M_S = 0.05


def _body_to_world_velocity(odom: Odometry) -> np.ndarray:
    """The estimate's velocity in ``map`` [m/s] (Odometry carries it in ``base_link``)."""
    return quat_to_rotmat(odom.orientation) @ np.asarray(odom.linear_velocity_body, float)
