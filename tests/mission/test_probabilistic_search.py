"""Algorithm 2 (thesis §4.3.3): the initial P_map, discounts, eq. 4.26–4.28, BestWaypoint, re-entry, the step.

Every expected number is derived by hand in the comments (or, for d⁺, by projecting a marker with
``core.camera_geometry.project``), not by the module under test.
"""

import math

import numpy as np
import pytest

from uavgnc.core.camera_geometry import mount_rotation, project
from uavgnc.core.detections import MarkerDetection, PoseWithCovariance
from uavgnc.core.known_map import KnownMap, MapBox
from uavgnc.core.rotations import euler_to_quat, quat_to_rotmat, rotmat_to_quat
from uavgnc.core.transforms import Transform
from uavgnc.harness.world_knowledge import known_map
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.probabilistic_search import (
    CameraFrame,
    CameraRole,
    ProbabilisticSearch,
    ProbabilisticSearchParams,
    SearchCamera,
    camera_to_map,
    discount,
    far_distance,
    free_cells,
    near_distance,
    open_space_prior,
    ptz_pose,
    round_heading_45,
    sight_lines_clear,
    top_edge_distance,
)

D = math.radians
TINY = KnownMap((0.0, 0.0, 0.0), (4.0, 3.0, 3.0), (MapBox((1.5, 1.5), (1.0, 1.0), 1.0),))  # 4 × 3 cells, (1,1) boxed
# down camera: straight down, image top to the front (R_BC columns: x_C = −y_B, y_C = −x_B, z_C = −z_B)
R_BC_DOWN = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
T_BC_DOWN = Transform(np.array([0.1, 0.0, -0.05]), rotmat_to_quat(R_BC_DOWN))
DOWN = SearchCamera(CameraRole.DOWN, T_BC_DOWN, D(50.6), 240)  # f = 120 / tan 25.3° = 253.9 px
# oblique test camera: 30° vfov, 240 rows → f = 120 / tan 15° = 447.85 px
OBLIQUE = SearchCamera(CameraRole.OBLIQUE, Transform(rotation=rotmat_to_quat(mount_rotation(0.0, D(30.0)))),
                       D(30.0), 240)


def _search(km, cameras=None, collaborative=(21, 22), **kw):
    return ProbabilisticSearch(km, cameras or {"down": DOWN, "cam": OBLIQUE}, collaborative,
                               ProbabilisticSearchParams(**kw))


def _cells(mask):
    return {tuple(int(v) for v in c) for c in np.argwhere(mask)}


def _detection(marker_id, t_CT, frame_id="down", pose=True):
    p = PoseWithCovariance(np.asarray(t_CT, float), np.array([1.0, 0.0, 0.0, 0.0])) if pose else None
    return MarkerDetection(0, marker_id, np.zeros((4, 2)), "DICT_4X4_50", frame_id, p, 0.19)


# ---------------------------------------------------------------- free cells and the initial map

def test_free_cells_block_any_overlap_but_not_a_shared_border_and_grow_by_the_clearance():
    grid = _search(TINY).grid
    assert grid.shape == (4, 3)
    assert _cells(~free_cells(TINY, grid)) == {(1, 1)}  # box edges on the cell borders: neighbours free
    half = KnownMap(TINY.lower_m, TINY.upper_m, (MapBox((2.0, 1.5), (0.5, 0.5), 0.2),))  # x ∈ [1.75, 2.25]
    assert _cells(~free_cells(half, grid)) == {(1, 1), (2, 1)}  # partial overlap blocks, even a low box
    grown = free_cells(TINY, grid, clearance_m=0.1)  # x ∈ [0.9, 2.1], y ∈ [0.9, 2.1]: columns 0–2 all blocked
    assert _cells(grown) == {(3, 0), (3, 1), (3, 2)}


def test_open_space_prior_counts_the_free_cells_of_each_3x3_neighbourhood():
    # free neighbours (cell itself included, beyond the field = not free), [ix][iy]:
    expected = np.array([[3, 5, 3], [5, 0, 5], [5, 8, 5], [4, 6, 4]]) / 53.0  # 11 + 10 + 18 + 14 = 53
    s = _search(TINY)
    np.testing.assert_allclose(s.P, expected, atol=1e-15)
    np.testing.assert_allclose(open_space_prior(s.free, 1), s.free / 11.0)  # k = 1: uniform over the free cells
    np.testing.assert_allclose(_search(TINY, prior="uniform").P, s.free / 11.0)
    s.P[:] = 0.0
    s.reset()
    assert s.P[2, 1] == pytest.approx(8 / 53)


def test_the_ldc2021_known_map_has_150_free_cells_and_other_arena_files_work_too():
    # blocked by overlap (hand count, ARENAS.md boxes): b1 4, b2 6, b3 8, b4 6, b5 4, b6 12, b7 3, b8 6, PTZ pole 1
    s = _search(known_map(load_arena("ldc2021")))
    assert s.grid.shape == (20, 10) and s.n_free == 200 - 50
    assert s.P.sum() == pytest.approx(1.0)
    for (x0, y0), (x1, y1) in (((-5.8, -2.0), (-4.2, 2.0)), ((5.8, 0.2), (7.2, 2.8)), ((-1.5, -2.8), (2.0, -1.8))):
        ix = slice(math.floor(x0 + 10), math.ceil(x1 + 10))
        iy = slice(math.floor(y0 + 5), math.ceil(y1 + 5))
        assert s.P[ix, iy].max() > 0  # every (unknown) robot region has probable cells
    for arena in ("ldc2022", "flyart"):
        other = _search(known_map(load_arena(arena)))
        assert other.P.sum() == pytest.approx(1.0) and other.grid.resolution_m == 1.0


# ---------------------------------------------------------------- discount and renormalisation

def test_discount_sets_the_observed_cells_to_the_value_and_scales_up_the_others():
    P = np.full(11, 1 / 11)
    obs = np.zeros(11, bool)
    obs[4] = True
    out = discount(P, obs, 0.1 / 11)
    assert out[4] == pytest.approx(0.1 / 11)
    np.testing.assert_allclose(np.delete(out, 4), 10.9 / 110)  # (1 − 0.1/11) / 10
    assert out.sum() == pytest.approx(1.0)
    np.testing.assert_allclose(discount(out, obs, 0.1 / 11), out)  # already at the value: unchanged
    everything = discount(P, np.ones(11, bool), 0.5 / 11)
    np.testing.assert_allclose(everything, 1 / 11)  # all observed: min(p, v) = v everywhere, normalised


def test_discount_only_decreases_and_keeps_the_ratio_of_the_unobserved_cells():
    s = _search(TINY, discount_fraction=0.9)  # v = 0.9/11 = 0.0818: above 3/53 = 0.0566, below 8/53 = 0.151
    mask = np.zeros((4, 3), bool)
    mask[0, 0] = mask[2, 1] = True
    s._apply(mask)
    assert s.P[0, 0] == pytest.approx(3 / 53)  # already lower than v: kept
    assert s.P[2, 1] == pytest.approx(0.9 / 11)
    kept = 3 / 53 + 0.9 / 11
    assert s.P[1, 0] == pytest.approx(5 / 53 * (1 - kept) / (42 / 53))  # the other 42/53 share 1 − kept
    assert s.P[1, 0] / s.P[3, 1] == pytest.approx(5 / 6)
    assert s.P.sum() == pytest.approx(1.0) and s.P[1, 1] == 0.0


def test_discount_area_takes_the_cells_within_the_radius():
    s = _search(KnownMap((0.0, 0.0, 0.0), (6.0, 6.0, 3.0)), prior="uniform")
    n = s.discount_area((2.5, 2.5, 0.1), 1.5)  # the cell, 4 neighbours at 1 m, 4 diagonals at 1.41 m; 2 m out
    assert n == 9
    v = 0.05 / 36
    assert s.P[2, 2] == pytest.approx(v) and s.P[1, 1] == pytest.approx(v) and s.P[3, 2] == pytest.approx(v)
    assert s.P[4, 2] == pytest.approx((1 - 9 * v) / 27)
    assert s.discount_area((2.5, 2.5), 1.0) == 5
    assert _search(TINY).discount_area((1.5, 1.5), 1.0) == 4  # the boxed cell itself is not counted


# ---------------------------------------------------------------- eq. 4.28, d⁺, the 45° strip

def test_near_distance_is_eq_4_28():
    assert near_distance(1.2, D(30), D(30)) == pytest.approx(1.2)  # tan 45° = 1
    assert near_distance(1.5, D(45), D(30)) == pytest.approx(1.5 / math.sqrt(3))  # tan 60° = √3
    assert near_distance(1.5, D(80), D(30)) == 0.0  # bottom edge past the nadir
    assert near_distance(1.5, D(-20), D(30)) == math.inf  # the whole image above the horizon
    assert top_edge_distance(2.0, D(40), D(20)) == pytest.approx(2 * math.sqrt(3))  # 2 / tan 30°
    assert top_edge_distance(2.0, D(10), D(30)) == math.inf


def test_far_distance_from_the_focal_length_and_zoom_matches_a_projected_marker():
    assert far_distance(1.0, 500.0, 0.2, 20.0) == pytest.approx(2.0)  # √(500·0.2·1/20 − 1)
    assert far_distance(1.0, 1000.0, 0.2, 20.0) == pytest.approx(3.0)  # zoom 2: √(10 − 1)
    assert math.isnan(far_distance(1.0, 50.0, 0.2, 20.0))  # 10 px... even at the nadir: 50·0.2/1 = 10 < 20
    f, h, s, n = 600.0, 1.4, 0.19, 15.0
    d = far_distance(h, f, s, n)
    # a marker flat on the floor at d, the optical axis through its centre: its shortest projected side ≈ n
    pitch = math.atan2(h, d)
    R_MC = mount_rotation(0.0, pitch)
    corners = np.array([[d + a, b, 0.0] for a, b in ((-s / 2, -s / 2), (s / 2, -s / 2), (s / 2, s / 2),
                                                      (-s / 2, s / 2))])
    K = np.array([[f, 0, 320.0], [0, f, 240.0], [0, 0, 1]])
    px = project(K, np.zeros(5), (corners - [0.0, 0.0, h]) @ R_MC)
    sides = np.linalg.norm(px - np.roll(px, 1, axis=0), axis=1)
    assert sides.min() == pytest.approx(n, rel=0.02)


def test_heading_rounds_to_the_nearest_45_degrees():
    assert [round_heading_45(D(a)) for a in (0, 22.4, 22.6, 100, -100, 170, -170, 337.6, 292.4)] == \
        [0, 0, 1, 2, 6, 4, 4, 0, 6]


def test_the_forward_strip_runs_from_d_minus_to_d_plus_along_the_rounded_heading():
    # camera at (0.5, 0.5, 1.2), 30° down, vfov 30°, marker plane z = 0, 5 px: d⁻ = 1.2 (tan 45°),
    # d⁺ = √(447.85·0.19·1.2/5 − 1.44) = 4.357, d_top = 1.2 / tan 15° = 4.478
    s = _search(KnownMap((0.0, 0.0, 0.0), (10.0, 6.0, 3.0)), target_height_m=0.0, min_marker_side_px=5.0)
    east = ptz_pose((0.5, 0.5, 1.2), D(10), D(30))  # 10° → east: cells at 2, 3, 4 m (1 m < d⁻, 5 m > d⁺)
    assert _cells(s.fov_cells(OBLIQUE, east)) == {(2, 0), (3, 0), (4, 0)}
    ne = ptz_pose((0.5, 0.5, 1.2), D(40), D(30))  # 40° → 45°: diagonal cells at 1.41, 2.83, 4.24 m (5.66 out)
    assert _cells(s.fov_cells(OBLIQUE, ne)) == {(1, 1), (2, 2), (3, 3)}
    # zoom 2: vfov 15.26°, d⁻ = 1.2/tan 37.63° = 1.56, d⁺ = √(895.7·0.19·1.2/5 − 1.44) = 6.28, but the top image
    # edge meets the floor at 1.2/tan 22.37° = 2.92: only the cell at 2 m
    assert _cells(s.fov_cells(OBLIQUE, east, zoom=2.0)) == {(2, 0)}
    # the same through a body pose: yaw 40° and the camera's own 30° pitch
    T_MB = Transform(np.array([0.5, 0.5, 1.2]), euler_to_quat(0.0, 0.0, D(40)))
    out = s.update(0, T_MB, [CameraFrame("cam")])
    assert out.discounted_cells == 3 and out.intruder is None
    assert s.P[2, 2] == pytest.approx(0.05 / 60) and s.P.sum() == pytest.approx(1.0)


def test_zoom_moves_the_ptz_strip_out():
    # camera 2 m high (marker plane 0), 20° down, vfov 30° at zoom 1, f = 447.85·zoom, 10 px:
    # zoom 1: d⁻ = 2/tan 35° = 2.86, d⁺ = √(17.02 − 4) = 3.61                     → 3 m
    # zoom 2: vfov 15.26°, d⁻ = 2/tan 27.63° = 3.82, d⁺ = √(34.04 − 4) = 5.48     → 4, 5 m
    # zoom 3: vfov 10.19°, d⁻ = 2/tan 25.09° = 4.27, d_top = 2/tan 14.90° = 7.52,
    #         d⁺ = √(51.06 − 4) = 6.86                                            → 5, 6 m
    ptz = SearchCamera(CameraRole.OBLIQUE, ptz_pose((0.5, 0.5, 2.0), 0.0, D(20)), D(30), 240, fixed_in_map=True)
    s = _search(KnownMap((0.0, 0.0, 0.0), (10.0, 2.0, 3.0)), {"ptz": ptz}, target_height_m=0.0,
                min_marker_side_px=10.0)
    assert [_cells(s.fov_cells(ptz, ptz.T_BC, z)) for z in (1, 2, 3)] == \
        [{(3, 0)}, {(4, 0), (5, 0)}, {(5, 0), (6, 0)}]
    far_body = Transform(np.array([100.0, 100.0, 50.0]))  # the PTZ ignores the drone's pose
    assert s.update(0, far_body, [CameraFrame("ptz", zoom=2.0)]).discounted_cells == 2


def test_known_boxes_hide_the_cells_behind_them():
    # camera (0.5, 1.5, 1.2) looking east (as above: 2, 3, 4 m); a thin box x ∈ [2.9, 3.0], y ∈ [1, 2] blocks
    # cell 2; the sight line to cell 3 is 0.24 m high at x = 2.9 (t = 0.8), to cell 4 0.48 m (t = 0.6)
    cam = ptz_pose((0.5, 1.5, 1.2), 0.0, D(30))
    field = ((0.0, 0.0, 0.0), (10.0, 3.0, 3.0))
    kw = {"target_height_m": 0.0, "min_marker_side_px": 5.0}
    assert _cells(_search(KnownMap(*field), **kw).fov_cells(OBLIQUE, cam)) == {(2, 1), (3, 1), (4, 1)}
    tall = KnownMap(*field, (MapBox((2.95, 1.5), (0.1, 1.0), 3.0),))
    assert _cells(_search(tall, **kw).fov_cells(OBLIQUE, cam)) == set()
    low = KnownMap(*field, (MapBox((2.95, 1.5), (0.1, 1.0), 0.3),))
    assert _cells(_search(low, **kw).fov_cells(OBLIQUE, cam)) == {(4, 1)}
    assert _cells(_search(low, occlusion=False, **kw).fov_cells(OBLIQUE, cam)) == {(3, 1), (4, 1)}


def test_sight_lines_segment_box_cases():
    box = [(2.0, -1.0, 0.0, 3.0, 1.0, 2.0)]
    level = sight_lines_clear((0, 0, 1), [(5, 0, 1), (5, 0, 5), (1.5, 0, 1)], box)  # along x: flat y and z
    assert level.tolist() == [False, True, True]
    pole = [(-0.03, -0.03, 0.0, 0.03, 0.03, 2.75)]  # the PTZ mount; the line is 2.716 m high 3 cm out
    assert not sight_lines_clear((0, 0, 2.8), [(1, 0, 0)], pole, self_clearance_m=0.0)[0]
    assert sight_lines_clear((0, 0, 2.8), [(1, 0, 0)], pole, self_clearance_m=0.1)[0]


def test_down_camera_discounts_the_cell_below_while_the_marker_is_large_enough():
    # nadir side f s / h = 253.9·0.19 / h ≥ 15 px up to h = 3.216 m above the marker plane (0.09 m)
    s = _search(TINY)
    assert s.update(0, Transform(np.array([3.2, 2.7, 3.09])), [CameraFrame("down")]).discounted_cells == 1
    assert s.P[3, 2] == pytest.approx(0.05 / 11)
    before = s.P.copy()
    assert s.update(0, Transform(np.array([0.5, 0.5, 3.5])), [CameraFrame("down")]).discounted_cells == 0
    np.testing.assert_array_equal(s.P, before)


# ---------------------------------------------------------------- Camera2Map, BestWaypoint, re-entry

def test_camera_to_map_is_eq_4_26_on_a_hand_composed_pose():
    # body at (2, 1, 1.5) yawed 90°; down camera at (0.1, 0, −0.05) in B; marker at (0.2, 0.3, 1.4) in C:
    # in B: (0.1, 0, −0.05) + 0.2·(0, −1, 0) + 0.3·(−1, 0, 0) + 1.4·(0, 0, −1) = (−0.2, −0.2, −1.45);
    # in M: yaw 90° maps (x, y, z) → (−y, x, z): (0.2, −0.2, −1.45) + (2, 1, 1.5) = (2.2, 0.8, 0.05)
    T_MB = Transform(np.array([2.0, 1.0, 1.5]), euler_to_quat(0.0, 0.0, D(90)))
    np.testing.assert_allclose(camera_to_map((0.2, 0.3, 1.4), T_MB, T_BC_DOWN), [2.2, 0.8, 0.05], atol=1e-12)
    # a level forward camera (R_BC columns x_C = −y_B, y_C = −z_B, z_C = x_B; not symmetric) at (0.2, 0, 0.1):
    # marker 0.1 right, 0.2 down, 3 ahead → B: (0.2 + 3, −0.1, 0.1 − 0.2) = (3.2, −0.1, −0.1) → M: (1.1, 5.2, 1.4)
    R_BC_FWD = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    T_BC_FWD = Transform(np.array([0.2, 0.0, 0.1]), rotmat_to_quat(R_BC_FWD))
    T_MB_FWD = Transform(np.array([1.0, 2.0, 1.5]), euler_to_quat(0.0, 0.0, D(90)))
    np.testing.assert_allclose(camera_to_map((0.1, 0.2, 3.0), T_MB_FWD, T_BC_FWD), [1.1, 5.2, 1.4], atol=1e-12)
    # thesis form: p_OB + b_MO with R_MO = I
    p_OB, b_MO = np.array([1.5, 1.2, 1.6]), np.array([0.5, -0.2, -0.1])
    T_MB2 = Transform(p_OB + b_MO, euler_to_quat(0.0, 0.0, D(90)))
    np.testing.assert_allclose(camera_to_map((0.2, 0.3, 1.4), T_MB2, T_BC_DOWN), [2.2, 0.8, 0.05], atol=1e-12)
    # inverse of the marker-localization measurement model y = R_CB R_OB^T (t_MT − b − p_OB) + t_CB (4.14)
    T_CB = T_BC_DOWN.inverse()
    y = quat_to_rotmat(T_CB.rotation) @ quat_to_rotmat(T_MB2.rotation).T @ (np.array([2.2, 0.8, 0.05]) - b_MO
                                                                            - p_OB) + T_CB.translation
    np.testing.assert_allclose(y, [0.2, 0.3, 1.4], atol=1e-12)


def test_best_waypoint_is_the_argmax_and_ties_go_to_the_cell_nearest_the_drone():
    s = _search(TINY)
    assert s.best_waypoint((0.0, 0.0)) == (2.5, 1.5)  # 8/53 is the unique maximum
    u = _search(TINY, prior="uniform")
    assert u.best_waypoint((3.2, 2.9)) == (3.5, 2.5)
    assert u.best_waypoint((0.1, 0.1)) == (0.5, 0.5)
    open_field = _search(KnownMap((0.0, 0.0, 0.0), (4.0, 3.0, 3.0)), prior="uniform")
    assert open_field.best_waypoint((2.0, 1.5)) == (1.5, 1.5)  # (1.5, 1.5) and (2.5, 1.5) at 0.5 m: lower ix


def test_greedy_search_with_the_down_camera_visits_every_free_cell_once():
    s = _search(TINY, prior="uniform")
    here = np.array([0.5, 0.5, 1.0])
    visited = []
    for _ in range(11):
        out = s.update(0, Transform(here), [CameraFrame("down")])
        visited.append(s.grid.cell_of(here[:2]))
        here = np.array([*out.waypoint_xy, 1.0])
    assert len(set(visited)) == 11 and (1, 1) not in visited


def test_reentry_concentrates_around_the_last_sighting_on_free_cells():
    row = KnownMap((0.0, 0.0, 0.0), (5.0, 1.0, 3.0), (MapBox((3.5, 0.5), (1.0, 1.0), 1.0),))
    s = _search(row)
    s.reenter(10_000_000, (0.5, 0.5), 0)  # σ = 0.3 m/s · 10 s = 3 m; distances 0, 1, 2, (3 blocked), 4
    w = np.exp(-np.array([0.0, 1.0, 4.0, 0.0, 16.0]) / 18.0) * [1, 1, 1, 0, 1]
    np.testing.assert_allclose(s.P[:, 0], w / w.sum(), rtol=1e-12)
    s.reenter(0, (0.5, 0.5), 0)  # σ = 0.5 m (the minimum)
    w = np.exp(-np.array([0.0, 1.0, 4.0, 0.0, 16.0]) / 0.5) * [1, 1, 1, 0, 1]
    np.testing.assert_allclose(s.P[:, 0], w / w.sum(), rtol=1e-12)
    with pytest.raises(ValueError, match="no intruder sighting"):
        _search(row).reenter(0)


# ---------------------------------------------------------------- the step API

def test_update_ends_the_search_at_the_intruder_and_leaves_the_map_alone():
    s = _search(KnownMap((0.0, 0.0, 0.0), (6.0, 4.0, 3.0)))
    P0 = s.P.copy()
    T_MB = Transform(np.array([2.0, 1.0, 1.5]), euler_to_quat(0.0, 0.0, D(90)))
    frames = [CameraFrame("cam"), CameraFrame("down", (_detection(5, (0, 0, 1.4)), _detection(23, (0.2, 0.3, 1.4))))]
    out = s.update(7, T_MB, frames)
    assert out.intruder_found and out.intruder.marker_id == 23 and out.intruder.frame_id == "down"
    np.testing.assert_allclose(out.waypoint_xy, (2.2, 0.8), atol=1e-12)
    np.testing.assert_array_equal(s.P, P0)
    s.reenter(7 + 10_000_000)  # from the recorded sighting: σ = 3 m around (2.2, 0.8) → cell (2, 0) is the top
    assert s.best_waypoint((0.0, 0.0)) == (2.5, 0.5)


def test_update_discounts_around_a_collaborative_robot_and_not_its_frame():
    s = _search(KnownMap((0.0, 0.0, 0.0), (6.0, 6.0, 3.0)), prior="uniform")
    T_MB = Transform(np.array([2.0, 1.0, 1.5]), euler_to_quat(0.0, 0.0, D(90)))
    # robot 21 at (2.2, 0.8) (as in the Camera2Map test); cell centres with (x−2.2)² + (y−0.8)² ≤ 2.25:
    # (1.5, 0.5) 0.58, (2.5, 0.5) 0.18, (3.5, 0.5) 1.78, (1.5, 1.5) 0.98, (2.5, 1.5) 0.58, (3.5, 1.5) 2.18;
    # out: (0.5, 0.5) 2.98, (0.5, 1.5) 3.38, (2.5, 2.5) 2.98, (4.5, 0.5) 5.38
    out = s.update(0, T_MB, [CameraFrame("down", (_detection(21, (0.2, 0.3, 1.4)),))])
    assert out.intruder is None and [c.marker_id for c in out.collaborative] == [21]
    assert _cells(s.P < 1 / 36) == {(1, 0), (2, 0), (3, 0), (1, 1), (2, 1), (3, 1)} and out.discounted_cells == 6
    # a pad marker is no robot: the frame discounts its field of view (the cell below the drone)
    assert s.update(0, Transform(np.array([5.5, 5.5, 1.0])), [CameraFrame("down", (_detection(3, (0, 0, 1)),))]
                    ).discounted_cells == 1
    # a robot marker without a pose: nothing is discounted
    before = s.P.copy()
    assert s.update(0, T_MB, [CameraFrame("down", (_detection(24, (0, 0, 1), pose=False),))]).discounted_cells == 0
    np.testing.assert_array_equal(s.P, before)


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="collaborative ids"):
        _search(TINY, collaborative=(5, 21))
    with pytest.raises(KeyError, match="zed"):
        _search(TINY).update(0, Transform(), [CameraFrame("zed")])
    with pytest.raises(ValueError, match="prior"):
        ProbabilisticSearchParams(prior="regions")
    with pytest.raises(ValueError, match="neighbourhood_cells"):
        ProbabilisticSearchParams(neighbourhood_cells=2)
    with pytest.raises(ValueError, match="no free cell"):
        _search(KnownMap((0.0, 0.0, 0.0), (1.0, 1.0, 3.0), (MapBox((0.5, 0.5), (1.0, 1.0), 1.0),)))
