"""The batched square-target fast mode (``sim.virtual_detectors``: stacked projection, one ``mj_multiRay`` per
frame) gives the numbers of the per-target loop it replaced (``_reference_squares.py``), bit for bit: sightings
(true and noisy corners, side, angle, probability), the RNG state after them, and the detections with their
PnP poses, over seeded sweeps of camera poses in LDC 2021 (ArUco pads, robot tops, boxes), LDC 2020 (QR pads)
and LDC 2022 (a wall marker, seen from behind the wall too). The sweeps are checked to contain every way a
candidate is dropped (from behind, out of the image, too small / oblique, occluded) and targets at the image
border. The batched building blocks are checked on their own against their per-item forms."""

import functools
import math
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np
import pytest
from _reference_squares import (
    ReferenceMarkerDetector,
    ReferenceQrDetector,
    reference_project,
    reference_sightings,
    reference_visible,
)

from uavgnc.core.detections import diagonal_intersection
from uavgnc.core.rotations import rotmat_to_quat
from uavgnc.io.arena_yaml import load_arena
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.vehicles import vehicle_spec
from uavgnc.sim.virtual_detectors import (
    VirtualMarkerDetector,
    VirtualQrDetector,
    VirtualView,
    _diagonal_intersections,
    _row_dots,
    square_targets,
)

CAMERAS = {c.name: c for c in vehicle_cameras("rog2")}  # OpenMV down and front (distorted QVGA), ZED (VGA)
_ENGINES: dict[str, SimEngine] = {}


def engine(arena: str) -> SimEngine:
    if arena not in _ENGINES:
        _ENGINES[arena] = SimEngine(load_arena(arena), vehicle_spec("rog2"))
    return _ENGINES[arena]


def place_camera(e: SimEngine, spec, p_cam, axis, roll: float) -> None:
    """Put the vehicle so that camera ``spec`` sits at ``p_cam`` [m] looking along ``axis``, rolled by ``roll``."""
    z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    x = np.cross(z, (0.0, 0.0, 1.0) if abs(z[2]) < 0.95 else (1.0, 0.0, 0.0))
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    c, s = math.cos(roll), math.sin(roll)
    R_MC = np.column_stack((c * x + s * y, -s * x + c * y, z))
    R_MB = R_MC @ spec.R_BC.T
    p_body = np.asarray(p_cam) - R_MB @ np.asarray(spec.position_m)
    e.reset(p_body[:2], z_m=float(p_body[2]), orientation=rotmat_to_quat(R_MB))


def random_pose(rng, e: SimEngine, spec, targets) -> None:
    """A camera near a random target, aimed at it with an error up to ~ the half field of view (so targets
    land anywhere in the image and over its border), sometimes below the floor or behind a wall (the target
    seen from behind), sometimes anywhere looking anywhere."""
    t = targets[rng.integers(len(targets))]
    centre = np.array(e.data.geom_xpos[t.geom_id])
    normal = np.array(e.data.geom_xmat[t.geom_id]).reshape(3, 3)[:, 2]
    u = rng.uniform()
    if u < 0.1:  # anywhere
        p_cam = np.array([rng.uniform(-10, 10), rng.uniform(-5, 5), rng.uniform(0.2, 3.0)])
        axis = rng.normal(size=3)
    else:
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        if u < 0.2:  # behind the target's face
            d -= (1.0 + d @ normal) * normal
        else:  # in front of it, mostly
            d += (0.8 - d @ normal) * normal
        d /= np.linalg.norm(d)
        p_cam = centre + rng.uniform(0.4, 7.0) * d
        axis = centre - p_cam + rng.normal(scale=0.35 * np.linalg.norm(centre - p_cam), size=3)
    place_camera(e, spec, p_cam, axis, rng.uniform(-math.pi, math.pi))


def same_sightings(a, b) -> None:
    assert len(a) == len(b)
    for s, r in zip(a, b, strict=True):
        assert s.target is r.target
        assert np.array_equal(s.true_corners_px, r.true_corners_px)
        assert np.array_equal(s.corners_px, r.corners_px)
        assert (s.side_px, s.angle_rad, s.probability) == (r.side_px, r.angle_rad, r.probability)
        assert all(type(x) is float for x in (s.side_px, s.angle_rad, s.probability))


def same_detections(a, b, key) -> None:
    assert [key(d) for d in a] == [key(d) for d in b]
    for d, r in zip(a, b, strict=True):
        assert np.array_equal(d.corners, r.corners)
        assert np.array_equal(d.pose.position, r.pose.position)
        assert np.array_equal(d.pose.orientation, r.pose.orientation)
        assert np.array_equal(d.pose.covariance, r.pose.covariance)
        assert d.reprojection_error_px == r.reprojection_error_px or (
            math.isnan(d.reprojection_error_px) and math.isnan(r.reprojection_error_px))


SWEEPS = [  # arena, detector kind, camera, poses
    ("ldc2021", "aruco", "down", 140),
    ("ldc2021", "aruco", "front", 140),
    ("ldc2021", "aruco", "zed", 60),
    ("ldc2020", "qr", "down", 100),
    ("ldc2020", "qr", "zed", 100),
    ("ldc2022", "aruco", "front", 60),
]
@functools.cache
def sweep(arena: str, kind: str, camera: str, poses: int) -> tuple[list[tuple[str, str]], list]:
    """Run the batched and the per-target detector side by side over ``poses`` random poses, asserting equality
    at each; return the reference's drop reasons and the sightings."""
    e = engine(arena)
    spec = CAMERAS[camera]
    view = VirtualView(e.model, e.data, spec)
    new_cls, ref_cls = (VirtualMarkerDetector, ReferenceMarkerDetector) if kind == "aruco" else \
        (VirtualQrDetector, ReferenceQrDetector)
    seed = sum(map(ord, arena + camera))
    targets = square_targets(e.model, e.arena)
    new = new_cls(view, e.arena, np.random.default_rng(seed), targets=targets)
    ref = ref_cls(view, e.arena, np.random.default_rng(seed), targets=targets)
    assert len(new.targets) > 0
    key = (lambda d: d.marker_id) if kind == "aruco" else (lambda d: d.text)
    rng = np.random.default_rng(seed + 1)
    reasons: list[tuple[str, str]] = []
    seen = []
    for _ in range(poses):
        random_pose(rng, e, spec, new.targets)
        got, want = new.sightings(), reference_sightings(ref, reasons)
        same_sightings(got, want)
        assert new.rng.bit_generator.state == ref.rng.bit_generator.state
        seen += got
        same_detections(new.detect(7), ref.detect(7), key)
        assert new.rng.bit_generator.state == ref.rng.bit_generator.state
    return reasons, seen


@pytest.mark.parametrize("case", SWEEPS, ids=["-".join(map(str, c[:3])) for c in SWEEPS])
def test_batched_sightings_and_detections_equal_the_per_target_loop(case):
    reasons, seen = sweep(*case)
    assert len(reasons) + len(seen) > 0


def test_the_sweeps_cover_every_way_of_being_dropped_and_the_image_border():
    results = {case[:3]: sweep(*case) for case in SWEEPS}
    why = [w for reasons, _ in results.values() for _, w in reasons]
    counts = {w: why.count(w) for w in ("behind", "image", "probability", "occluded")}
    assert min(counts.values()) >= 10, counts
    for arena in ("ldc2021", "ldc2020"):  # both kinds: seen, and occluded by the boxes
        assert sum(len(seen) for (a, _, _), (_, seen) in results.items() if a == arena) >= 20
        assert any(w == "occluded" for (a, _, _), (r, _) in results.items() if a == arena for _, w in r)
    assert any(w == "behind" for _, w in results[("ldc2022", "aruco", "front")][0])  # the wall marker from behind
    near_border = 0
    for (_, _, camera), (_, seen) in results.items():
        w, h = CAMERAS[camera].width_px, CAMERAS[camera].height_px
        for s in seen:
            uv = s.true_corners_px
            near_border += min(uv[:, 0].min() + 0.5, uv[:, 1].min() + 0.5, w - 0.5 - uv[:, 0].max(),
                               h - 0.5 - uv[:, 1].max()) < 4.0
    assert near_border >= 5


# --- the batched building blocks against their per-item forms ------------------------------------------------
def test_project_sets_equals_project_of_each_set():
    e = engine("ldc2021")
    rng = np.random.default_rng(3)
    counts = np.zeros(2, dtype=int)  # points inside, outside the image
    for camera in ("down", "front", "zed"):
        view = VirtualView(e.model, e.data, CAMERAS[camera])
        for _ in range(20):
            place_camera(e, CAMERAS[camera], rng.uniform(-3, 3, 3), rng.normal(size=3), rng.uniform(-3, 3))
            view.update()
            p_MC, R_MC = view.pose_in_map()
            ahead = rng.uniform(0.2, 5.0, size=(6, 4, 1)) * np.concatenate(
                (rng.uniform(-0.9, 0.9, size=(6, 4, 2)), np.ones((6, 4, 1))), axis=2)  # around the field of view
            pts = p_MC + np.concatenate((ahead @ R_MC.T, rng.normal(scale=3.0, size=(6, 4, 3))))  # and anywhere
            uv, inside = view.project_sets(pts, p_MC, R_MC)
            assert uv.shape == (12, 4, 2) and inside.shape == (12, 4)
            inside_2px = view.project_sets(pts, p_MC, R_MC, 2.0)[1]  # 2 px inside the border
            many = np.concatenate([pts] * 5)  # 240 points: the numpy path of _image (48: point by point)
            many_uv, many_in = view.project_sets(many, p_MC, R_MC, 2.0)
            assert np.array_equal(many_uv, np.concatenate([uv] * 5))
            assert np.array_equal(many_in, np.concatenate([inside_2px] * 5))
            counts += (inside.sum(), (~inside).sum())
            for k in range(len(pts)):
                ref_uv, ref_in = reference_project(view, pts[k], p_MC, R_MC)
                assert np.array_equal(uv[k], ref_uv) and np.array_equal(inside[k], ref_in)
                now_uv, now_in = view.project(pts[k], p_MC, R_MC)
                assert np.array_equal(now_uv, ref_uv) and np.array_equal(now_in, ref_in)
                within = (ref_uv >= 1.5) & (ref_uv <= (view.width - 2.5, view.height - 2.5))
                off_border = ref_in & within.all(axis=1)
                assert np.array_equal(inside_2px[k], off_border)
    assert counts.min() > 300, counts


def test_pointwise_projection_rounds_as_the_numpy_one():
    rng = np.random.default_rng(6)
    pc = rng.normal(size=(24000, 3)) * rng.uniform(0.01, 20.0, size=(24000, 1))  # behind, far out, folded back
    pc[::7, 2] = np.abs(pc[::7, 2])
    pc[::11, 2] = rng.uniform(-1e-6, 2e-6, size=len(pc[::11]))  # at the front limit
    for camera in ("down", "zed"):  # distorted OpenMV, undistorted ZED
        view = VirtualView(engine("ldc2021").model, engine("ldc2021").data, CAMERAS[camera])
        for margin in (0.0, 2.0):
            want_uv, want_in = view._image(pc, margin)  # > _POINTWISE_MAX points: numpy
            assert np.array_equal(want_uv, reference_project(view, pc, np.zeros(3), np.eye(3))[0])
            parts = [view._image(pc[k:k + 40], margin) for k in range(0, len(pc), 40)]
            assert np.array_equal(np.concatenate([u for u, _ in parts]), want_uv)
            assert np.array_equal(np.concatenate([i for _, i in parts]), want_in)
            assert 0.05 < want_in.mean() < 0.95


def test_visible_equals_one_mj_ray_per_point():
    e = engine("ldc2021")  # eight boxes, two pads on boxes, robots
    view = VirtualView(e.model, e.data, CAMERAS["front"])
    rng = np.random.default_rng(4)
    total = hidden = 0
    for _ in range(100):
        place_camera(e, CAMERAS["front"], (rng.uniform(-9, 9), rng.uniform(-4.5, 4.5), rng.uniform(0.1, 2.9)),
                     rng.normal(size=3), 0.0)
        view.update()
        p_MC, _ = view.pose_in_map()
        pts = np.column_stack((rng.uniform(-10, 10, 24), rng.uniform(-5, 5, 24), rng.uniform(0.0, 3.0, 24)))
        pts[:2] = p_MC + rng.normal(scale=0.004, size=(2, 3))  # within the tolerance: no ray
        got = view.visible(pts, p_MC, 0.01)
        assert np.array_equal(got, reference_visible(view, pts, p_MC, 0.01))
        total, hidden = total + len(pts), hidden + int(np.sum(~got))
    assert 0.2 * total < hidden < 0.9 * total  # both outcomes well represented


def test_row_dots_and_diagonal_intersections_round_as_the_per_item_forms():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(2000, 3)) * rng.uniform(0.01, 30, (2000, 1)), rng.normal(size=(2000, 3))
    R = rng.normal(size=(2000, 3, 3))
    assert np.array_equal(np.sqrt(_row_dots(a, a)), [np.linalg.norm(x) for x in a])
    assert np.array_equal(_row_dots(R[:, :, 2], b), [R[i][:, 2] @ b[i] for i in range(len(b))])
    quads = rng.uniform(0, 320, size=(500, 4, 2))
    quads[:20, 2] = quads[:20, 0]  # a zero diagonal: degenerate, the mean is taken
    quads[20:40, 3] = quads[20:40, 1] + 1e-14  # nearly so
    got = _diagonal_intersections(quads)
    assert np.array_equal(got, [diagonal_intersection(q) for q in quads])
