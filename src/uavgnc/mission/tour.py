"""A waypoint tour over a known map: global planning on the 2-D map, trapezoidal legs, hovers over the goals.

The LDC 2021 drone flies between pads on the known map (§4.3.4: Dijkstra/A* on the 2-D map at the flight
altitude, pruned path, trapezoidal velocity profile eq. 4.29–4.36). ``WaypointTour`` does that in the ``map``
frame: after the take-off it plans, for each goal in turn, an A* path on the known obstacles that reach the
flight altitude (inflated by ``clearance_m``), removes collinear points and takes line-of-sight shortcuts,
flies it with ``guidance.trajectory.PathTrajectory`` (position, velocity and acceleration feed-forward), hovers
``dwell_s`` over the goal (where the downward camera sees the pad's marker), and repeats the goal list until
``flight_time_s`` has passed; then it lands where it is. Boxes lower than the flight altitude are flown over
(the altimeter then reads the box top, §4.3.2).

A goal is ``(x, y)`` — flown at the lap's altitude (``lap_altitudes_m`` cycled per pass over the list, default
``altitude_m``) with the heading kept — or ``(x, y, z, yaw)``, a view of ``mission.view_tour`` (NaN z or yaw: as
for ``(x, y)``). A leg between altitudes climbs in place first or descends over the goal last, and is planned at
the higher of the two, so a descent never meets a box flown over (one trapezoid runs along the whole path, so
the vehicle rounds those corners by its tracking lag, centimetres: within the overfly and box margins). The yaw
turns toward the goal's at ``yaw_rate_rad_s`` from the leg's start; the dwell counts from when both position and
yaw are reached.

With ``clearance_sigmas`` > 0 each leg is planned with the clearance grown by that many σ of the horizontal
position estimate (``Odometry.pose_covariance``, which ``mission.localization.MapFrameFlight`` fills with the
localization filter's covariance): a drone unsure of where it is keeps further from the boxes; a goal it finds
no such path to is skipped for that round (the vehicle hovers ``dwell_s`` where it is, then tries the next goal).
"""

from __future__ import annotations

import enum
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavgnc.core.clock import us_to_seconds
from uavgnc.core.known_map import KnownMap
from uavgnc.core.messages import Odometry, TrajectorySetpoint
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.rotations import wrap_angle, yaw_of_quat
from uavgnc.guidance.grids import GridSpec, boxes_2d, inflate, with_border
from uavgnc.guidance.search import GridGraph, GridSearch, PlanningError, prune_collinear, shortcut
from uavgnc.guidance.trajectory import PathTrajectory, TrapezoidLimits
from uavgnc.mission.companion import CompanionOutputs
from uavgnc.mission.launch import LaunchedMission, LaunchParams, ProgramInputs


@dataclass(frozen=True)
class TourParams:
    """Parameters of a waypoint tour."""

    altitude_m: float = unit("m", 1.5, "flight altitude above the floor")
    clearance_m: float = unit("m", 0.45, "obstacle inflation: vehicle radius + margin")
    net_clearance_m: float = unit("m", 0.45, "distance kept from the nets (VO degrades near the black wall)")
    overfly_margin_m: float = unit("m", 0.4, "boxes lower than altitude − margin are flown over")
    resolution_m: float = unit("m", 0.1, "planning grid cell (§4.3.4)")
    v_max_m_s: float = unit("m/s", 0.5, "cruise speed")
    a_max_m_s2: float = unit("m/s^2", 0.4, "acceleration and deceleration")
    dwell_s: float = unit("s", 3.0, "hover over each goal")
    flight_time_s: float = unit("s", 600.0, "tour length; then land")
    settled_speed_m_s: float = unit("m/s", 0.1, "take-off hover counts as settled below this speed")
    yaw_rate_rad_s: float = unit("rad/s", 0.5, "turn rate toward a goal's yaw")
    lap_altitudes_m: tuple[float, ...] = unit("m", (), "altitude of each lap of the goals, cycled; () = altitude_m")
    clearance_sigmas: float = unit("", 0.0, "extra clearance in σ of the horizontal position estimate (0: none)")
    keep_out_xy: tuple[tuple[float, float, float, float], ...] = unit(
        "m", (), "rectangles (x0, y0, x1, y1) never entered, e.g. where VO is unreliable (the LDC black wall)")

    def __post_init__(self) -> None:
        if any(not (math.isfinite(a) and a > 0) for a in self.lap_altitudes_m):
            raise ValueError(f"TourParams.lap_altitudes_m must be positive, got {self.lap_altitudes_m!r}")
        check_positive("TourParams", altitude_m=self.altitude_m, resolution_m=self.resolution_m,
                       yaw_rate_rad_s=self.yaw_rate_rad_s,
                       v_max_m_s=self.v_max_m_s, a_max_m_s2=self.a_max_m_s2, flight_time_s=self.flight_time_s)
        check_non_negative("TourParams", clearance_m=self.clearance_m, dwell_s=self.dwell_s,
                           clearance_sigmas=self.clearance_sigmas,
                           overfly_margin_m=self.overfly_margin_m, net_clearance_m=self.net_clearance_m)


def goal_rows(goals: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Goals as ``(n, 4)`` rows ``(x, y, z, yaw)`` [m, rad]; ``(x, y)`` goals get NaN z and yaw (module docstring).
    ValueError for other shapes or non-finite positions."""
    rows = []
    for i, goal in enumerate(goals):
        r = np.asarray(goal, float).reshape(-1)
        if len(r) not in (2, 4) or not np.all(np.isfinite(r[:2])):
            raise ValueError(f"tour goal {i} must be finite (x, y) or (x, y, z, yaw) rows of an (n, 2) or (n, 4) "
                             f"list, got {tuple(r)}")
        rows.append(r if len(r) == 4 else np.array([r[0], r[1], math.nan, math.nan]))
    return np.array(rows).reshape(-1, 4)


def nearest_neighbour_order(start: Sequence[float], goals: Sequence[Sequence[float]]) -> list[int]:
    """Indices of ``goals`` (points of any dimension, as ``start``) in greedy nearest-neighbour order from
    ``start`` (a short tour, not optimal)."""
    left = list(range(len(goals)))
    here = np.asarray(start, float)
    order = []
    while left:
        k = min(left, key=lambda i: float(np.linalg.norm(np.asarray(goals[i], float) - here)))
        order.append(k)
        left.remove(k)
        here = np.asarray(goals[k], float)
    return order


class _Stage(enum.Enum):
    FLYING = "flying"
    DWELLING = "dwelling"
    DONE = "done"


class WaypointTour(LaunchedMission):
    """Companion program touring ``goals_xy`` [m, map frame] on ``known_map`` (see the module docstring),
    launched by ``mission.launch.Launcher`` and landed by it at the end of the tour.

    Raises ``PlanningError`` at construction if a goal lies inside an inflated obstacle.
    """

    def __init__(self, known_map: KnownMap, goals_xy: Sequence[Sequence[float]] | np.ndarray,
                 params: TourParams | None = None) -> None:
        self.params = p = params or TourParams()
        if len(goals_xy) == 0:
            raise ValueError("WaypointTour needs at least one goal")
        self.goals = goal_rows(goals_xy)  # may be replaced before the flight (rows as ``goal_rows`` makes them)
        lo, hi = known_map.lower_m, known_map.upper_m
        self.grid = GridSpec.covering(lo[:2], hi[:2], p.resolution_m)
        self._known_map = known_map
        self.altitudes = p.lap_altitudes_m or (p.altitude_m,)
        self._footprints = known_map.footprint_boxes()
        # (boxes reaching the altitude, extra clearance) → (occupancy, graph, search), built when first needed
        self._planners: dict[tuple[tuple, float], tuple[np.ndarray, GridGraph, GridSearch]] = {}
        self.occupancy, self._graph, self._search = self._planner(self.altitudes[0])
        for i, g in enumerate(self.goals):
            for alt in ((g[2],) if math.isfinite(g[2]) else self.altitudes):
                cell = self.grid.cell_of(g[:2])
                if not self.grid.contains(cell) or self.occupancy_at(alt)[cell]:
                    raise PlanningError(f"goal {i} at ({g[0]:.2f}, {g[1]:.2f}) m is inside an obstacle or its "
                                        f"{p.clearance_m} m clearance at {alt} m")
        self._limits = TrapezoidLimits(p.v_max_m_s, p.a_max_m_s2, p.a_max_m_s2)
        super().__init__(LaunchParams(p.altitude_m, p.settled_speed_m_s, land_at_end=True))
        self._stage = _Stage.FLYING
        self._leg: PathTrajectory | None = None
        self._leg_start_us = 0
        self._goal_index = 0
        self._yaw = 0.0  # heading at the start of the current turn [rad]
        self._turn = (0.0, 0)  # (signed angle [rad], start t_us) of the turn toward the goal's yaw
        self._arrived_us = 0
        self._hold = np.zeros(3)
        self._tour_start_us: int | None = None
        self.legs_flown = 0
        self.planning_failures = 0

    def occupancy_at(self, altitude_m: float, extra_m: float = 0.0) -> np.ndarray:
        """The inflated planning occupancy at ``altitude_m`` [m] with the clearance grown by ``extra_m`` [m]
        (cached; ``grid`` gives the cells)."""
        return self._planner(altitude_m, extra_m)[0]

    def _planner(self, altitude_m: float, extra_m: float = 0.0) -> tuple[np.ndarray, GridGraph, GridSearch]:
        """The planner at ``altitude_m``, cached by what it depends on: the boxes that reach that altitude and
        the extra clearance (altitudes that see the same boxes share one; a follow set-point that moves in
        height does not rebuild it every step)."""
        tall = tuple(b for b in self._footprints if b[4] > altitude_m - self.params.overfly_margin_m)
        key = (tall, float(extra_m))
        if key not in self._planners:
            self._planners[key] = self._planner_at(tall, float(extra_m))
        return self._planners[key]

    def _planner_at(self, tall: Sequence[tuple[float, ...]], extra_m: float = 0.0) \
            -> tuple[np.ndarray, GridGraph, GridSearch]:
        """Inflated occupancy of the boxes ``tall`` (footprint rows) and the nets, grown by ``extra_m`` [m], its
        graph and search."""
        p = self.params
        border = with_border(np.zeros(self.grid.shape, bool))
        occupancy = inflate(boxes_2d(self.grid, tall), p.clearance_m + extra_m, p.resolution_m) | \
            inflate(border, p.net_clearance_m + extra_m, p.resolution_m)
        xs, ys = self.grid.centers(0), self.grid.centers(1)
        for x0, y0, x1, y1 in p.keep_out_xy:
            occupancy[np.ix_((xs >= x0) & (xs <= x1), (ys >= y0) & (ys <= y1))] = True
        graph = GridGraph(occupancy)
        return occupancy, graph, GridSearch(graph)

    @property
    def goals(self) -> np.ndarray:
        """The goal rows ``(n, 4)``: x, y [m], z [m] or NaN, yaw [rad] or NaN (``goal_rows``)."""
        return self._goals

    @goals.setter
    def goals(self, goals: Sequence[Sequence[float]] | np.ndarray) -> None:
        """Replace the goals (rows as ``goal_rows`` makes them); unlike the constructor's, they are not checked
        against the obstacles: a goal that turns out unreachable is skipped in flight."""
        self._goals = goal_rows(goals)

    @property
    def done(self) -> bool:
        return self._stage is _Stage.DONE

    @property
    def phase(self) -> str:
        return self._stage.value

    def plan_leg(self, from_xy: Sequence[float], to_xy: Sequence[float]) -> np.ndarray:
        """Waypoints ``(n, 2)`` [m] of a pruned, shortcut A* path (start and goal exact)."""
        start, goal = self.grid.cell_of(from_xy), self.grid.cell_of(to_xy)
        if self.occupancy[start]:  # drifted into the inflated band: leave it by the nearest free cell
            free = np.argwhere(~self.occupancy)
            if not len(free):
                raise PlanningError(f"no free cell at this clearance to leave ({from_xy[0]:.2f}, {from_xy[1]:.2f}) m")
            start = tuple(free[np.argmin(np.sum((free - np.asarray(start)) ** 2, axis=1))])
        result = self._search.plan(start, goal)
        if not result.found:
            raise PlanningError(f"no path from {tuple(from_xy)} to {tuple(to_xy)}: {result.reason}")
        cells = shortcut(self._graph, prune_collinear(result.cells))
        xy = self.grid.center_of(cells) if len(cells) >= 2 else np.zeros((2, 2))
        xy[0], xy[-1] = from_xy, to_xy
        return xy

    def _setpoint(self, t_us: int, position: np.ndarray, velocity: np.ndarray | None = None,
                  acceleration: np.ndarray | None = None) -> TrajectorySetpoint:
        zero = np.zeros(3)
        yaw, yaw_rate = self._turn_yaw(t_us)
        return TrajectorySetpoint(t_us, position, zero if velocity is None else velocity,
                                  zero if acceleration is None else acceleration, yaw, yaw_rate)

    def _turn_yaw(self, t_us: int) -> tuple[float, float]:
        """Heading set-point and feed-forward rate [rad, rad/s] of the turn toward the goal's yaw at ``t_us``."""
        angle, start_us = self._turn
        rate = self.params.yaw_rate_rad_s
        done = abs(angle) / rate
        tau = us_to_seconds(t_us - start_us)
        if tau >= done:
            return wrap_angle(self._yaw + angle), 0.0
        return wrap_angle(self._yaw + math.copysign(rate * tau, angle)), math.copysign(rate, angle)

    def _turn_end_us(self) -> int:
        angle, start_us = self._turn
        return start_us + round(abs(angle) / self.params.yaw_rate_rad_s * 1e6)

    def _extra_clearance(self, odom: Odometry | None) -> float:
        """``clearance_sigmas`` × the largest horizontal 1σ of the position estimate [m], in steps of one planning
        cell (so that grids are reused); 0 without a covariance."""
        cov = None if odom is None else odom.pose_covariance
        if self.params.clearance_sigmas <= 0 or cov is None or not np.all(np.isfinite(cov[:2, :2])):
            return 0.0
        sigma = math.sqrt(max(float(np.max(np.linalg.eigvalsh(np.asarray(cov)[:2, :2]))), 0.0))
        res = self.params.resolution_m
        return math.ceil(self.params.clearance_sigmas * sigma / res - 1e-9) * res

    def leg_path(self, here: Sequence[float], goal_xy: Sequence[float], altitude_m: float,
                 odom: Odometry | None = None) -> np.ndarray:
        """The 3-D waypoints ``(n, 3)`` [m] of a leg from ``here`` (x, y, z) to ``goal_xy`` at ``altitude_m``: climb
        in place, the planned path at the higher of the two altitudes, descent over the goal (``PlanningError``
        when there is no path at that clearance)."""
        cruise = max(float(here[2]), float(altitude_m))
        self.occupancy, self._graph, self._search = self._planner(cruise, self._extra_clearance(odom))
        xy = self.plan_leg(here[:2], goal_xy)
        return np.vstack([here, [here[0], here[1], cruise], np.column_stack([xy, np.full(len(xy), cruise)]),
                          [goal_xy[0], goal_xy[1], altitude_m]])

    def _start_leg(self, t_us: int, here: np.ndarray, odom: Odometry | None = None) -> None:
        goal = self.goals[self._goal_index % len(self.goals)]
        lap_altitude = self.altitudes[(self._goal_index // len(self.goals)) % len(self.altitudes)]
        altitude = float(goal[2]) if math.isfinite(goal[2]) else lap_altitude
        self._yaw = self._turn_yaw(t_us)[0]
        self._turn = (0.0, t_us)
        try:
            path = self.leg_path(here, goal[:2], altitude, odom)
        except PlanningError:
            self.planning_failures += 1
            self._goal_index += 1  # skip an unreachable goal this round: hover where it is, heading kept
            self._hold = here
            self._stage, self._leg_start_us, self._arrived_us = _Stage.DWELLING, t_us, t_us
            return
        if math.isfinite(goal[3]):
            self._turn = (wrap_angle(float(goal[3]) - self._yaw), t_us)
        self._leg = PathTrajectory(path, self._limits, self._yaw)
        self._leg_start_us = t_us
        self._stage = _Stage.FLYING

    def begin(self, inputs: ProgramInputs) -> TrajectorySetpoint:
        t, odom = inputs.t_us, inputs.odometry
        self._yaw = yaw_of_quat(odom.orientation)
        self._turn = (0.0, t)
        self._tour_start_us = t
        here = np.array([odom.position[0], odom.position[1], self.params.altitude_m])
        self._start_leg(t, here, odom)
        return self._setpoint(t, here)

    def fly(self, inputs: ProgramInputs) -> CompanionOutputs:
        t, odom = inputs.t_us, inputs.odometry
        assert self._tour_start_us is not None
        if self._stage is _Stage.DONE or us_to_seconds(t - self._tour_start_us) > self.params.flight_time_s:
            self._stage = _Stage.DONE  # the launcher lands
            return CompanionOutputs()
        tau = us_to_seconds(t - self._leg_start_us)
        if self._stage is _Stage.FLYING:
            assert self._leg is not None
            if tau >= self._leg.duration:
                self.legs_flown += 1
                self._hold = self._leg.waypoints[-1].copy()
                self._goal_index += 1
                self._stage, self._leg_start_us = _Stage.DWELLING, t
                self._arrived_us = max(t, self._turn_end_us())
                return CompanionOutputs(setpoint=self._setpoint(t, self._hold))
            s = self._leg.sample(tau)
            return CompanionOutputs(setpoint=self._setpoint(t, s.position[0], s.velocity[0], s.acceleration[0]))
        if us_to_seconds(t - self._arrived_us) >= self.params.dwell_s:
            self._start_leg(t, self._hold, odom)
        return CompanionOutputs(setpoint=self._setpoint(t, self._hold))


def tour_goals(known_map: KnownMap, params: TourParams | None = None) -> list[tuple[float, float]]:
    """The known markers' ``(x, y)`` in nearest-neighbour order from the take-off point, ending back there;
    markers on boxes too tall to fly over at ``params.altitude_m`` are left out."""
    p = params or TourParams()
    ids = sorted(i for i, m in known_map.markers.items() if m[2] <= p.altitude_m - p.overfly_margin_m)
    xy = [known_map.markers[i][:2] for i in ids]
    order = nearest_neighbour_order(known_map.start_m[:2], xy)
    goals = [tuple(float(v) for v in xy[k]) for k in order]
    return [*goals, tuple(float(v) for v in known_map.start_m[:2])]

