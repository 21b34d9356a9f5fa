"""OctoMap mapping (nav.mapping, nav.elevation): the LDC 2021 arena mapped from geometric stereo clouds along a
lawn-mower flight meets the issue-7 targets; .bt round trip; 2-D slices and elevation grids match the boxes."""

import dataclasses
import math

import numpy as np
import pyoctomap
import pytest
from scipy.ndimage import binary_dilation, binary_erosion

from uavgnc.core.messages import PointCloud
from uavgnc.core.rotations import euler_to_quat, quat_to_rotmat, rotmat_to_quat
from uavgnc.core.transforms import Transform
from uavgnc.guidance.grids import GridSpec, boxes_2d
from uavgnc.harness.map_scoring import world_solids
from uavgnc.io.arena_yaml import load_arena
from uavgnc.nav.elevation import elevation_from_octomap, elevation_from_points
from uavgnc.nav.mapping import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    OctoMapParams,
    OctoMapper,
    bin_points,
    cloud_to_map,
)
from uavgnc.nav.voxel_scoring import solid_grid, voxel_scores
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.ray_depth import RayDepthCamera
from uavgnc.sim.stereo import StereoParams
from uavgnc.sim.vehicles import vehicle_spec

RES = 0.1
ALTITUDES_M = (1.3, 2.8)


def _lawn_mower(arena):
    """Ground-truth poses (x, y, z, yaw): 4 rows along x 3 m apart (the outer ones 0.5 m from the nets), every
    2 m, at two altitudes, looking 4 ways; poses closer than 0.2 m to a box are left out (flown round)."""
    X, Y, _ = arena.size_m
    poses = []
    for z in ALTITUDES_M:
        for j, y in enumerate(np.linspace(-Y / 2 + 0.5, Y / 2 - 0.5, 4)):
            xs = np.arange(-X / 2 + 1.0, X / 2 - 0.9, 2.0)
            for x in xs[::-1] if j % 2 else xs:
                if any(b.contains_xy(x, y, 0.2) and z < b.height + 0.2 for b in arena.boxes):
                    continue
                poses.extend((x, y, z, yaw) for yaw in (0.0, math.pi / 2, math.pi, -math.pi / 2))
    return poses


def _map_flight(name):
    """The map of a built-in arena after the flight, with the ground truth and the stacked map-frame points."""
    # without the black wall on the south net: the slice and elevation checks compare with the boxes alone
    arena = dataclasses.replace(load_arena(name), black_wall=False)
    e = SimEngine(arena, vehicle_spec("rog2"))
    spec = next(c for c in vehicle_cameras("rog2") if c.name == "zed")
    cam = RayDepthCamera(e.model, e.data, spec, stereo=StereoParams(stride=6), rng=np.random.default_rng(7))
    mapper = OctoMapper(OctoMapParams(resolution_m=RES))
    clouds = []
    for x, y, z, yaw in _lawn_mower(arena):
        e.reset((x, y), yaw, z_m=z)
        cloud = cam.measure(0)
        p, R = cam.pose_in_map()
        T_MC = Transform(p, rotmat_to_quat(R))
        mapper.insert_point_cloud(cloud, T_MC)
        clouds.append(cloud_to_map(cloud, T_MC)[0])
    X, Y, Z = arena.size_m
    boxes = world_solids(arena, e.model, e.data, robots=True)  # the robots stand still here
    floor = [(-X / 2 - 3, -Y / 2 - 3, -0.5, X / 2 + 3, Y / 2 + 3, 0.0)]
    return {"arena": arena, "mapper": mapper, "boxes": boxes, "floor": floor, "points": np.concatenate(clouds),
            "lower": (-X / 2, -Y / 2, -RES), "upper": (X / 2, Y / 2, Z)}


@pytest.fixture(scope="module")
def flight():
    return _map_flight("ldc2021")


@pytest.mark.parametrize("arena", ["ldc2021", "ldc2022"])
def test_map_of_the_arena_meets_the_issue_targets(flight, arena):
    if arena != "ldc2021":
        flight = _map_flight(arena)
    m = flight["mapper"]
    occ = m.occupied_centres()
    obstacles = voxel_scores(occ, flight["boxes"], flight["lower"], flight["upper"], RES, background=flight["floor"])
    assert obstacles.n_surface > 10000
    assert obstacles.recall >= 0.95  # issue 7: >= 95 % of obstacle voxels found
    assert obstacles.false_positive_rate <= 0.02  # ... <= 2 % of free voxels marked occupied
    assert obstacles.false_positive_rate < 1e-3 and obstacles.precision > 0.99
    with_floor = voxel_scores(occ, flight["boxes"] + flight["floor"], flight["lower"], flight["upper"], RES)
    assert with_floor.n_surface > obstacles.n_surface + 15000  # the floor is seen too
    assert with_floor.recall >= 0.97
    assert m.n_clouds == len(_lawn_mower(flight["arena"])) and m.n_points > 1e6


def test_point_queries_agree_with_the_voxel_sets(flight):
    m = flight["mapper"]
    occ = m.occupied_centres()
    assert m.is_occupied(occ[0]) and np.all(m.classify(occ[:200]) == OCCUPIED)
    assert np.all(m.occupancy(occ[:200]) > 0.5)
    free = m.free_centres()
    assert np.all(m.classify(free[::5000]) == FREE)
    inside_b3 = np.array([[-3.0, 0.0, 1.5]])  # the interior of a solid box is never observed
    assert m.classify(inside_b3)[0] == UNKNOWN and np.isnan(m.occupancy(inside_b3)[0])
    assert not m.is_occupied(inside_b3[0]) and not m.is_occupied([0.0, 0.0, 50.0])
    mid_air = np.array([[0.0, 0.0, 1.5], [-9.0, -4.2, 1.0]])
    assert np.all(m.classify(mid_air) == FREE)


def test_bt_round_trip_keeps_every_voxel(flight, tmp_path):
    m = flight["mapper"]
    path = m.write_bt(tmp_path / "map.bt")
    assert path.stat().st_size > 1000 and path.read_bytes().startswith(b"# Octomap OcTree binary file")
    back = OctoMapper.read_bt(path)
    a, b = m.occupied_centres(), back.occupied_centres()
    assert len(a) == len(b)
    np.testing.assert_allclose(np.unique(np.round(a / RES), axis=0), np.unique(np.round(b / RES), axis=0))
    probe = np.vstack([a[::997], m.free_centres()[::9973], [[-3.0, 0.0, 1.5]]])
    np.testing.assert_array_equal(back.classify(probe), m.classify(probe))
    live = m.occupancy(probe)
    assert np.sum((live > 0.13) & (live < 0.97)) > 10  # probabilities the thresholded .bt does not keep ...
    m.write_bt(tmp_path / "again.bt")
    np.testing.assert_array_equal(m.occupancy(probe), live)  # ... and the live map still has after writing
    assert back.params.resolution_m == RES
    with pytest.raises(FileNotFoundError):
        OctoMapper.read_bt(tmp_path / "missing.bt")


def test_grids_use_the_guidance_cell_convention(flight):
    m = flight["mapper"]
    lower, upper = (-10.0, -5.0, 0.0), (10.0, 5.0, 2.95)  # not a whole number of cells along z
    grid = m.occupancy_grid_3d(lower, upper, RES)
    spec = GridSpec.covering(lower, upper, RES)
    assert grid.shape == spec.shape == (200, 100, 30)
    i, j, k = np.argwhere(grid)[123]
    centre = np.array(lower) + (np.array([i, j, k]) + 0.5) * RES
    np.testing.assert_allclose(centre, spec.center_of((i, j, k)))
    assert m.is_occupied(centre)
    coarse = m.occupancy_grid_3d(lower, upper, 0.5)
    assert coarse.shape == GridSpec.covering(lower, upper, 0.5).shape
    assert coarse.sum() < grid.sum() and coarse[i // 5, j // 5, k // 5]
    unknown = m.occupancy_grid_3d(lower, upper, RES, unknown_occupied=True)
    assert unknown[70, 50, 15] and not grid[70, 50, 15]  # inside box b3: unknown, so blocked for a cautious planner
    assert np.all(unknown >= grid)


def test_slice_2d_equals_the_rasterised_boxes_within_one_cell(flight):
    m, arena = flight["mapper"], flight["arena"]
    lo, hi, band = (-10.0, -5.0), (10.0, 5.0), (0.5, 1.0)
    spec = GridSpec.covering(lo, hi, RES)
    tall = [b for b in flight["boxes"] if b[5] >= band[0] and b[2] <= band[1]]
    truth = boxes_2d(spec, [((b[0] + b[3]) / 2, (b[1] + b[4]) / 2, b[3] - b[0], b[4] - b[1], b[5]) for b in tall],
                     band)
    assert len(tall) == len(arena.boxes) + 1  # the PTZ pole too, the ground robots are below the band
    got = m.slice_2d(band, lo, hi, RES, unknown_occupied=True)  # footprints: box insides are never seen
    assert got.shape == truth.shape
    square = np.ones((3, 3), bool)
    boundary = binary_dilation(truth, square) & ~binary_erosion(truth, square, border_value=1)
    wrong = got != truth
    assert (wrong & ~boundary).sum() <= 20  # of 20000 cells (the thin PTZ pole is below the cell size)
    assert wrong.sum() < 0.5 * boundary.sum()
    assert (got & truth).sum() / (got | truth).sum() > 0.8
    outline = m.slice_2d(band, lo, hi, RES)
    assert outline.sum() < 0.6 * got.sum() and not outline[70, 50] and got[70, 50]  # b3's inside: unknown
    assert np.all(got[outline])


def test_elevation_grid_heights_of_the_boxes_within_one_voxel(flight):
    m, arena = flight["mapper"], flight["arena"]
    lo, hi = (-10.0, -5.0), (10.0, 5.0)
    from_map = elevation_from_octomap(m, lo, hi)
    from_cloud = elevation_from_points(flight["points"], lo, hi, RES, quantile=0.9)
    assert from_map.shape == from_cloud.shape == GridSpec.covering(lo, hi, RES).shape
    xs, ys = np.meshgrid(from_map.centers(0), from_map.centers(1), indexing="ij")
    floor = np.ones(from_map.shape, bool)
    for b in arena.boxes:
        near = ((xs > b.xy_min[0] - 0.3) & (xs < b.xy_max[0] + 0.3) & (ys > b.xy_min[1] - 0.3)
                & (ys < b.xy_max[1] + 0.3))
        floor &= ~near
        top = (xs > b.xy_min[0] + 0.2) & (xs < b.xy_max[0] - 0.2) & (ys > b.xy_min[1] + 0.2) & (ys < b.xy_max[1] - 0.2)
        if b.height > max(ALTITUDES_M):  # a top above the flight is never seen: unknown
            assert np.mean(from_map.known[top]) < 0.05
            continue
        if b.height > max(ALTITUDES_M) - 0.5:  # seen only at grazing angles, if at all: no height above the top
            assert np.all(from_map.heights_m[top & from_map.known] <= b.height + RES)
            continue
        for grid in (from_map, from_cloud):
            h = grid.heights_m[top]
            assert np.mean(np.isfinite(h)) > 0.95, b.name
            assert np.mean(np.abs(h[np.isfinite(h)] - b.height) <= RES) > 0.97, b.name
    for grid in (from_map, from_cloud):
        h = grid.heights_m[floor & grid.known]
        assert np.mean(grid.known[floor]) > 0.97
        assert np.mean(np.abs(h) <= RES) > 0.97  # the floor
    assert np.mean(from_map.observed) > 0.9 and np.all(from_map.observed[from_map.known])
    assert from_cloud.height_at(0.5, 3.0) == pytest.approx(0.7, abs=RES)
    assert np.isnan(from_map.height_at(50.0, 0.0))


def test_elevation_from_points_takes_the_highest_point_or_a_quantile():
    pts = np.array([[0.05, 0.05, 0.2], [0.05, 0.05, 0.9], [0.06, 0.04, 0.5], [0.15, 0.05, 1.0], [5.0, 5.0, 3.0]])
    g = elevation_from_points(pts, (0.0, 0.0), (0.3, 0.2), 0.1)
    assert g.shape == (3, 2)
    assert g.heights_m[0, 0] == 0.9 and g.heights_m[1, 0] == 1.0 and np.isnan(g.heights_m[2, 0])
    assert g.counts[0, 0] == 3 and g.observed[1, 0] and not g.observed[2, 1]
    assert elevation_from_points(pts, (0.0, 0.0), (0.3, 0.2), 0.1, quantile=0.5).heights_m[0, 0] == 0.5
    assert np.isnan(elevation_from_points(pts, (0.0, 0.0), (0.3, 0.2), 0.1, min_points=2).heights_m[1, 0])
    with pytest.raises(ValueError, match="quantile"):
        elevation_from_points(pts, (0.0, 0.0), (0.3, 0.2), 0.1, quantile=1.5)


def test_voxel_scores_definition_on_a_single_box():
    box = (0.0, 0.0, 0.0, 0.4, 0.4, 0.4)  # 4 x 4 x 4 voxels standing on the floor slab
    floor = (-1.0, -1.0, -0.5, 1.0, 1.0, 0.0)
    lower, upper = (-0.5, -0.5, -0.1), (0.9, 0.9, 0.9)
    solid = solid_grid([box], lower, upper, RES)
    assert solid.sum() == 64
    idx = np.argwhere(solid)
    side = np.any((idx[:, :2] == idx[:, :2].min(0)) | (idx[:, :2] == idx[:, :2].max(0)), axis=1)
    seen = idx[side | (idx[:, 2] == idx[:, 2].max())]  # all faces but the bottom one, which rests on the floor
    centres = np.array(lower) + (seen + 0.5) * RES
    s = voxel_scores(centres, [box], lower, upper, RES, background=[floor])
    assert s.n_surface == 64 - 8 - 4  # 4x4x4 minus the 2x2x2 hidden core and the 2x2 bottom-face centre
    assert s.recall == 1.0 and s.precision == 1.0 and s.n_false_positive == 0
    shifted = centres + np.array([RES, 0.0, 0.0])  # one cell off: still found within the tolerance
    assert voxel_scores(shifted, [box], lower, upper, RES, background=[floor]).recall == 1.0
    assert voxel_scores(shifted, [box], lower, upper, RES, 0, background=[floor]).recall < 0.9
    stray = np.vstack([centres, [[0.85, 0.85, 0.85]]])
    s2 = voxel_scores(stray, [box], lower, upper, RES, background=[floor])
    assert s2.n_false_positive == 1 and s2.false_positive_rate == pytest.approx(1 / s2.n_free)
    half = voxel_scores(centres[: len(centres) // 2], [box], lower, upper, RES, 0, background=[floor])
    assert 0.4 < half.recall < 0.6
    with pytest.raises(ValueError, match="boxes"):
        voxel_scores(centres, [(0.0, 0.0, 0.0, -1.0, 1.0, 1.0)], lower, upper, RES)


def test_cloud_to_map_and_insertion_of_a_point_cloud_message():
    T_MC = Transform([1.0, 2.0, 1.5], euler_to_quat(-math.pi / 2 - 0.2, 0.1, -math.pi / 2))
    pts_C = np.array([[0.0, 0.0, 2.0], [0.5, -0.2, 3.0], [np.nan, 0.0, 1.0]], dtype=np.float32)
    cloud = PointCloud(5, pts_C, "zed_optical_frame")
    p_M, origin = cloud_to_map(cloud, T_MC)
    np.testing.assert_allclose(p_M[:2], [T_MC.apply(p) for p in pts_C[:2].astype(float)], atol=1e-6)
    np.testing.assert_allclose(origin, [1.0, 2.0, 1.5])
    m = OctoMapper()
    assert m.insert_point_cloud(cloud, T_MC) == 2  # the NaN point is dropped
    assert m.is_occupied(p_M[0]) and m.is_occupied(p_M[1])
    mid = (origin + p_M[0]) / 2
    assert m.classify(mid[None])[0] == FREE
    far = origin + 8.0 * (p_M[0] - origin) / np.linalg.norm(p_M[0] - origin)  # beyond max_range: not integrated
    m.insert_cloud(far[None], origin)
    assert m.classify(far[None])[0] == UNKNOWN
    assert m.classify((origin + 4.0 * (far - origin) / 8.0)[None])[0] == FREE  # but cleared up to max_range
    np.testing.assert_allclose(quat_to_rotmat(T_MC.rotation) @ pts_C[0] + T_MC.translation, p_M[0], atol=1e-6)


def test_params_are_validated_and_grids_need_bounds():
    with pytest.raises(ValueError, match="prob_hit"):
        OctoMapParams(prob_hit=1.2)
    with pytest.raises(ValueError, match=r"prob_miss < 0\.5"):
        OctoMapParams(prob_miss=0.6)
    with pytest.raises(ValueError, match="resolution_m"):
        OctoMapParams(resolution_m=0.0)
    with pytest.raises(ValueError, match="finite"):
        OctoMapper().insert_cloud(np.zeros((1, 3)), [np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="upper > lower"):
        bin_points(np.zeros((1, 3)), (0, 0, 0), (1, 0, 1), RES)
    assert OctoMapper().insert_cloud(np.zeros((0, 3)), np.zeros(3)) == 0


def _reference_leaf_table(mapper, tmp_path):
    """The leaf table as OctoMap's own file path gives it (how the mapper read it before the .ot stream reader):
    write the pruned maximum-likelihood .bt of a copy, read it back and iterate its leaves."""
    tree = pyoctomap.OcTree(mapper.params.resolution_m)
    assert tree.readBinary(str(mapper.write_bt(tmp_path / "reference.bt")))
    centres, sizes, occ = [], [], []
    for it in tree.begin_leafs():
        c = np.array(it.getCoordinate())
        centres.append(c)
        sizes.append(it.getSize())
        occ.append(tree.isNodeOccupied(tree.search(c)))
    return np.array(centres).reshape(-1, 3), np.array(sizes, dtype=float), np.array(occ, dtype=bool)


def _reference_voxels(table, occupied, res):
    """Every finest voxel centre of the leaves of one class, expanded as the mapper always did."""
    centres, sizes, occ = table
    keep = occ if occupied else ~occ
    centres, sizes = centres[keep], sizes[keep]
    out = [centres[np.isclose(sizes, res)]]
    for s in np.unique(sizes[~np.isclose(sizes, res)]):
        k = round(s / res)
        offs = (np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) * res - s / 2
        out.append((centres[sizes == s][:, None, :] + offs[None]).reshape(-1, 3))
    return np.concatenate(out)


def _random_clouds(rng, n_clouds, n_points=4000):
    """Clouds of a room: floor, two walls, a box and a dense blob (so that pruned leaves of both classes appear),
    seen from random sensor positions; a few beams are longer than the 5 m range."""
    clouds = []
    for _ in range(n_clouds):
        origin = np.array([rng.uniform(-1.5, 1.5), rng.uniform(-1.5, 1.5), rng.uniform(0.6, 1.8)])
        k = n_points // 5
        floor = np.c_[rng.uniform(-4, 4, (k, 2)), rng.normal(0.0, 0.01, k)]
        wall_x = np.c_[np.full(k, 3.05), rng.uniform(-4, 4, k), rng.uniform(0, 2.5, k)]
        wall_y = np.c_[rng.uniform(-4, 4, k), np.full(k, -2.95), rng.uniform(0, 2.5, k)]
        box = np.c_[rng.uniform(0.4, 1.2, (k, 2)), rng.uniform(0.0, 1.0, k)]
        blob = rng.uniform([-1.6, 1.2, 0.4], [-1.2, 1.6, 0.8], (k, 3))
        far = origin + rng.normal(size=(20, 3)) * 4.0
        clouds.append((np.vstack([floor, wall_x, wall_y, box, blob, far]), origin))
    return clouds


def _assert_queries_match_the_reference(m, table, res):
    occ_ref, free_ref = _reference_voxels(table, True, res), _reference_voxels(table, False, res)
    np.testing.assert_array_equal(m.occupied_centres(), occ_ref)  # same centres, same order
    np.testing.assert_array_equal(m.free_centres(), free_ref)
    lo, hi = np.array([-0.5, -1.0, 0.2]), np.array([2.0, 1.5, 1.2])
    inside = np.all((occ_ref >= lo) & (occ_ref <= hi), axis=1)
    np.testing.assert_array_equal(m.occupied_centres(lo, hi), occ_ref[inside])
    for lower, upper, r in [((-4.0, -4.0, -0.2), (4.0, 4.0, 2.6), res), ((-3.97, -2.5, 0.03), (2.5, 3.3, 2.0), 0.25),
                            ((-1.05, -1.05, 0.55), (1.55, 1.25, 0.95), res)]:
        want = bin_points(occ_ref, lower, upper, r)
        np.testing.assert_array_equal(m.occupancy_grid_3d(lower, upper, r), want)
        want_u = want | ~(want | bin_points(free_ref, lower, upper, r))
        np.testing.assert_array_equal(m.occupancy_grid_3d(lower, upper, r, unknown_occupied=True), want_u)
    slices = [((0.5, 1.0), (-4.0, -4.0), (4.0, 4.0), res), ((0.55, 0.95), (-2.05, -3.0), (3.0, 2.0), 0.2),
              ((1.25, 1.25), (-4.0, -4.0), (4.0, 4.0), res), ((-0.05, 0.05), (-3.3, -3.3), (3.3, 3.3), res)]
    for band, lower, upper, r in slices:  # band edges on voxel centres too (inclusive)
        in_band_occ, in_band_free = (bin_points(c[(c[:, 2] >= band[0]) & (c[:, 2] <= band[1]), :2], lower, upper, r)
                                     for c in (occ_ref, free_ref))
        np.testing.assert_array_equal(m.slice_2d(band, lower, upper, r), in_band_occ)
        np.testing.assert_array_equal(m.slice_2d(band, lower, upper, r, unknown_occupied=True),
                                      in_band_occ | ~in_band_free)


def test_leaf_table_from_the_ot_stream_equals_octomaps_bt_leaves(tmp_path):
    rng = np.random.default_rng(11)
    m = OctoMapper(OctoMapParams(resolution_m=RES))
    assert len(m.occupied_centres()) == 0 and not m.slice_2d((0.5, 1.0), (-1, -1), (1, 1)).any()
    clouds = _random_clouds(rng, 6)
    for pts, origin in clouds[:4]:
        m.insert_cloud(pts, origin)
    table = _reference_leaf_table(m, tmp_path)
    got = m._leaf_table()
    for a, b in zip(got, table, strict=True):
        np.testing.assert_array_equal(a, b)  # the same leaves, in the same (depth-first) order
    sizes, occ = table[1], table[2]
    assert len(sizes) > 5000 and occ.sum() > 1000
    assert np.any(sizes[occ] > RES) and np.any(sizes[~occ] >= 4 * RES)  # pruned leaves of both classes
    _assert_queries_match_the_reference(m, table, RES)
    # a map read from a .bt holds pruned leaves, which insertion expands again: a mix of depths in the live tree
    back = OctoMapper.read_bt(m.write_bt(tmp_path / "map.bt"))
    for pts, origin in clouds[4:]:
        back.insert_cloud(pts, origin)
    back_table = _reference_leaf_table(back, tmp_path)
    for a, b in zip(back._leaf_table(), back_table, strict=True):
        np.testing.assert_array_equal(a, b)
    _assert_queries_match_the_reference(back, back_table, RES)
    n_before = len(back.occupied_centres())
    back.insert_cloud(*_random_clouds(rng, 1)[0])  # insertion invalidates the cached table
    assert len(back.occupied_centres()) != n_before
    np.testing.assert_array_equal(back.occupied_centres(),
                                  _reference_voxels(_reference_leaf_table(back, tmp_path), True, RES))


def test_ot_stream_walk_counts_the_nodes_it_used():
    from uavgnc.nav.octree_stream import stream_leaves as _stream_leaves

    def walk(children, log_odds):
        return _stream_leaves(np.array(children, np.uint8), np.array(log_odds, np.float32), np.float32(0.0))

    key, depth, occ, used = walk([0b10000001, 0, 0], [0.3, -1.0, 2.0])  # root with children 0 and 7
    assert used == 3 and list(depth) == [1, 1] and list(occ) == [False, True]
    half = 1 << 15
    assert list(key) == [0, half + (half << 16) + (half << 32)]  # the minimum corners of octants 0 and 7
    assert walk([0b11, 0], [0.0, 0.0])[3] == -1  # a missing child: the stream is inconsistent
    assert walk([0, 0], [0.0, 0.0])[3] == 1  # a node after the tree is complete is not read


def test_voxel_sets_use_the_mappers_occupancy_threshold():
    rng = np.random.default_rng(5)
    clouds = _random_clouds(rng, 3, n_points=2000)
    maps = [OctoMapper(OctoMapParams(occupancy_threshold=t)) for t in (0.5, 0.8)]
    for m in maps:
        for pts, origin in clouds:
            m.insert_cloud(pts, origin)
    default, strict = maps
    assert 0 < len(strict.occupied_centres()) < 0.9 * len(default.occupied_centres())  # 1 hit: p = 0.7 < 0.8
    occ, free = strict.occupied_centres(), strict.free_centres()
    assert np.all(strict.classify(occ) == OCCUPIED) and np.all(strict.classify(free[::7]) == FREE)
    assert len(occ) + len(free) == len(default.occupied_centres()) + len(default.free_centres())
