"""The mapping tour's views on the LDC 2021 known map: candidates where the tour can fly, coverage, order."""

import math

import numpy as np

from uavgnc.harness.localization_run import BLACK_WALL_KEEP_OUT, MAPPING_NET_CLEARANCE_M, view_camera
from uavgnc.harness.world_knowledge import known_map
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.tour import TourParams, WaypointTour
from uavgnc.mission.view_tour import ViewTourParams, mapping_goals, plan_tour_views, view_candidates


def _tour(keep_out=()):
    km = known_map(load_arena("ldc"))
    return km, WaypointTour(km, [km.start_m[:2]], TourParams(net_clearance_m=MAPPING_NET_CLEARANCE_M,
                                                             keep_out_xy=keep_out))


def test_candidates_lie_where_the_tour_can_fly_at_their_altitude():
    _, tour = _tour()
    c = view_candidates(tour, (0.8, 2.7), 0.3)
    assert set(np.unique(c[:, 2])) == {0.8, 2.7}
    for z in (0.8, 2.7):
        at = c[c[:, 2] == z]
        assert not any(tour.occupancy_at(z)[tour.grid.cell_of(p[:2])] for p in at)
    # more room at 2.7 m: the boxes lower than 2.3 m are flown over
    assert np.sum(c[:, 2] == 2.7) > np.sum(c[:, 2] == 0.8)


def test_the_views_cover_the_known_faces_and_the_black_wall_strip_hides_box_b2s_south_face():
    km, tour = _tour()
    plan = plan_tour_views(tour, km, view_camera("rog2"), ViewTourParams())
    assert plan.coverage >= 0.98 and plan.coverable_share >= 0.95
    assert 30 <= len(plan.views) <= 80
    for x, y, z, _ in plan.views:
        assert not tour.occupancy_at(z)[tour.grid.cell_of((x, y))]
    km, walled = _tour(BLACK_WALL_KEEP_OUT)
    strip = plan_tour_views(walled, km, view_camera("rog2"), ViewTourParams())
    assert strip.coverable_share < plan.coverable_share - 0.04  # b2's south face: 180 of 3554 samples


def test_mapping_goals_visit_every_view_and_pad_once_and_return_home():
    views = np.array([[5.0, 0.0, 2.7, 0.0], [1.0, 0.0, 0.8, math.pi], [3.0, 0.0, 1.5, 1.0]])
    goals = mapping_goals((0.0, 0.0), views, [(2.0, 0.0)], 1.5)
    np.testing.assert_allclose(goals[:, 0], [1.0, 2.0, 3.0, 5.0, 0.0])  # nearest first, then home
    assert np.isnan(goals[1, 3]) and goals[1, 2] == 1.5  # the pad: at the pad altitude, heading kept
    assert goals[-1, 2] == 1.5 and np.isnan(goals[-1, 3])
