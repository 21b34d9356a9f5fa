"""The waypoint tour over a known map: planning around tall boxes, over low ones, goal order and bad goals."""

import itertools

import numpy as np
import pytest

from uavgnc.core.known_map import KnownMap, MapBox
from uavgnc.guidance.search import PlanningError
from uavgnc.harness.world_knowledge import known_map
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.tour import TourParams, WaypointTour, nearest_neighbour_order, tour_goals

WALL = MapBox((0.0, 0.0), (0.4, 8.0), 3.0)  # a tall wall x ∈ [−0.2, 0.2], y ∈ [−4, 4]
LOW = MapBox((0.0, 0.0), (0.4, 8.0), 0.7)
FIELD = ((-5.0, -5.0, 0.0), (5.0, 5.0, 3.0))


def _segments_clear(xy, box: MapBox, clearance):
    """Densely sampled polyline stays outside the box grown by ``clearance``."""
    pts = np.concatenate([np.linspace(a, b, 200) for a, b in itertools.pairwise(xy)])
    dx = np.abs(pts[:, 0] - box.center_xy[0]) - box.size_xy[0] / 2
    dy = np.abs(pts[:, 1] - box.center_xy[1]) - box.size_xy[1] / 2
    dist = np.hypot(np.maximum(dx, 0), np.maximum(dy, 0))
    return float(dist.min()) >= clearance - 0.1  # one planning cell of tolerance


def test_a_leg_goes_around_a_tall_wall_with_clearance_and_over_a_low_one():
    params = TourParams(altitude_m=1.5, clearance_m=0.45)
    around = WaypointTour(KnownMap(*FIELD, (WALL,)), [(3.0, 0.0)], params).plan_leg((-3.0, 0.0), (3.0, 0.0))
    assert _segments_clear(around, WALL, 0.45)
    length = np.linalg.norm(np.diff(around, axis=0), axis=1).sum()
    shortest = 2 * np.hypot(2.8, 4.45) + 0.4 + 2 * 0.45 * np.pi / 4  # round the inflated end of the wall
    assert shortest - 0.1 < length < shortest + 0.5
    over = WaypointTour(KnownMap(*FIELD, (LOW,)), [(3.0, 0.0)], params).plan_leg((-3.0, 0.0), (3.0, 0.0))
    np.testing.assert_allclose(over, [[-3.0, 0.0], [3.0, 0.0]])  # straight over the 0.7 m box


def test_goals_inside_an_obstacle_are_refused_at_construction():
    with pytest.raises(PlanningError, match=r"goal 0 at \(0.10, 1.00\)"):
        WaypointTour(KnownMap(*FIELD, (WALL,)), [(0.1, 1.0)])


def test_tour_goals_of_ldc2021_visit_the_reachable_pads_and_return():
    km = known_map(load_arena("ldc2021"))
    goals = tour_goals(km, TourParams(altitude_m=1.5))
    assert len(goals) == 10  # pads 1–9 (7 is on the 0.7 m box), not 10 on the 2 m box, then back to the start
    assert goals[0] == (-8.8, -0.8) and goals[-1] == (-8.8, -0.8)
    assert (1.0, -1.0) not in goals and (0.5, 3.0) in goals
    WaypointTour(km, goals)  # every goal is reachable


def test_nearest_neighbour_order():
    assert nearest_neighbour_order((0, 0), [(5, 0), (1, 0), (2, 1)]) == [1, 2, 0]


def test_lap_altitudes_change_the_planning_grid():
    low_box = MapBox((0.0, 0.0), (2.0, 2.0), 1.0)
    params = TourParams(altitude_m=1.5, lap_altitudes_m=(0.8, 1.8))
    tour = WaypointTour(KnownMap(*FIELD, (low_box,)), [(3.0, 0.0), (-3.0, 0.0)], params)
    assert tour.occupancy_at(0.8)[tour.grid.cell_of((0.0, 0.0))]  # blocks at 0.8 m
    assert not tour.occupancy_at(1.8)[tour.grid.cell_of((0.0, 0.0))]  # flown over at 1.8 m
    # one planner per set of boxes in the way: every altitude above the box (and its margin) shares one
    assert tour.occupancy_at(1.8) is tour.occupancy_at(2.5) is not tour.occupancy_at(0.8)


def test_clearance_grows_with_the_uncertainty_of_the_position_estimate():
    from uavgnc.core.messages import Odometry

    short_wall = MapBox((0.0, 0.0), (0.4, 4.0), 3.0)
    params = TourParams(altitude_m=1.5, clearance_m=0.45, clearance_sigmas=3.0)
    tour = WaypointTour(KnownMap(*FIELD, (short_wall,)), [(3.0, 0.0)], params)
    sure = Odometry(0, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3), "map",
                    pose_covariance=np.diag([1e-4, 1e-4, 1e-4, 0, 0, 0]))
    unsure = Odometry(0, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3), "map",
                      pose_covariance=np.diag([0.04, 0.01, 0.01, 0, 0, 0]))  # σ_x = 0.2 m
    assert tour._extra_clearance(None) == 0.0
    assert tour._extra_clearance(sure) == pytest.approx(0.1)  # 3 × 1 cm, rounded up to one cell
    assert tour._extra_clearance(unsure) == pytest.approx(0.6)
    tour._start_leg(0, np.array([-3.0, 0.0, 1.5]), unsure)
    assert tour._leg is not None and tour.planning_failures == 0
    assert _segments_clear(tour._leg.waypoints[:, :2], short_wall, 0.45 + 0.6)


def test_a_view_goal_climbs_in_place_descends_over_the_goal_and_turns_to_its_yaw():
    low_box = MapBox((0.0, 0.0), (2.0, 2.0), 1.0)  # flown over at 1.8 m, an obstacle at 0.8 m
    goals = [(3.0, 0.0, 0.8, np.pi / 2), (-3.0, 0.0)]
    params = TourParams(altitude_m=1.8, yaw_rate_rad_s=0.5, dwell_s=1.0)
    tour = WaypointTour(KnownMap(*FIELD, (low_box,)), goals, params)
    assert np.isnan(tour.goals[1, 2]) and np.isnan(tour.goals[1, 3])
    # from over the box at 1.8 m to the view at 0.8 m: straight over the box, then down over the goal
    tour._start_leg(0, np.array([-0.5, 0.0, 1.8]))
    w = tour._leg.waypoints
    np.testing.assert_allclose(w[0], [-0.5, 0.0, 1.8])
    np.testing.assert_allclose(w[-2:], [[3.0, 0.0, 1.8], [3.0, 0.0, 0.8]])
    assert np.all(w[:-1, 2] == 1.8)
    # the yaw turns at 0.5 rad/s from the leg's start and stops at the goal's
    yaw, rate = tour._turn_yaw(1_000_000)
    assert yaw == pytest.approx(0.5) and rate == pytest.approx(0.5)
    assert tour._turn_yaw(10_000_000) == (pytest.approx(np.pi / 2), 0.0)
    # back up to 1.8 m for the next goal: the climb comes first, in place
    tour._goal_index = 1
    tour._start_leg(20_000_000, np.array([3.0, 0.0, 0.8]))
    w = tour._leg.waypoints
    np.testing.assert_allclose(w[:2], [[3.0, 0.0, 0.8], [3.0, 0.0, 1.8]])
    assert np.all(w[1:, 2] == 1.8)
    # the dwell over a view starts once its yaw is reached (the turn may outlast a short leg)
    assert tour._turn_end_us() == 20_000_000  # this goal keeps the heading: no turn


def test_view_goals_inside_an_obstacle_at_their_altitude_are_refused():
    low_box = MapBox((0.0, 0.0), (2.0, 2.0), 1.0)
    with pytest.raises(PlanningError, match=r"goal 0 at .* at 0\.8 m"):
        WaypointTour(KnownMap(*FIELD, (low_box,)), [(0.0, 0.0, 0.8, 0.0)])
    WaypointTour(KnownMap(*FIELD, (low_box,)), [(0.0, 0.0, 1.8, 0.0)])  # over the box: fine
    with pytest.raises(ValueError, match=r"\(n, 2\) or \(n, 4\)"):
        WaypointTour(KnownMap(*FIELD, (low_box,)), [(0.0, 0.0, 1.8)])


def test_the_dwell_waits_for_the_turn_and_a_skipped_view_keeps_the_heading():
    params = TourParams(altitude_m=1.5, yaw_rate_rad_s=0.5, dwell_s=1.0)
    tour = WaypointTour(KnownMap(*FIELD), [(0.5, 0.0, 1.5, np.pi / 2)], params)
    tour._start_leg(0, np.array([0.0, 0.0, 1.5]))
    assert tour._leg.duration < 3.0  # a 0.5 m leg ...
    assert tour._turn_end_us() == round(np.pi / 2 / 0.5 * 1e6)  # ... and a π/2 turn of 3.14 s: the dwell waits
    walled = KnownMap(*FIELD, (MapBox((3.0, 0.0), (0.4, 10.0), 3.0),))  # a wall across the field
    tour = WaypointTour(walled, [(4.0, 0.0, 1.5, np.pi / 2)], params)
    tour._start_leg(0, np.array([-4.0, 0.0, 1.5]))
    assert tour.planning_failures == 1 and tour.phase == "dwelling"
    assert tour._turn_yaw(2_000_000) == (0.0, 0.0)  # no turn toward the view it will not fly
