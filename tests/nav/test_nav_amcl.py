"""AMCL on the LDC 2022 2-D map (thesis §4.4.2, Fig. 4.38): map and likelihood field, the stereo scan, the
motion model, KLD-sampling, convergence from a pose spread and recovery after a kidnap.

The world is simulated open loop: a scripted flight at 1.5 m through the free space of the LDC 2022 arena
(``uavgnc.sim.arena``) with three *unmapped* square poles (ARENAS.md: 3–5 per round), the drifting ZED-like VO
of ``uavgnc.sim.sensors.vo``, and stereo point clouds made by ray casting the true 3-D boxes, nets and floor
from the forward ZED2i (110° × a few rows around the horizon) with the depth noise of Appendix C and random
mismatches. ``test_nav_hybrid`` reuses ``Flight`` and ``World``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np
import pytest

from uavgnc.core.messages import Odometry, PointCloud
from uavgnc.core.rotations import euler_to_quat, quat_mul, quat_to_rotmat, rotmat_to_quat, wrap_angle, yaw_of_quat
from uavgnc.core.transforms import Transform
from uavgnc.core.vo_model import AxisErrorModel, VoErrorModel, YawDriftModel
from uavgnc.io.arena_yaml import load_arena
from uavgnc.nav.amcl import Amcl, AmclParams
from uavgnc.nav.likelihood_field import LikelihoodField, LikelihoodFieldParams, OccupancyMap2D
from uavgnc.nav.particle_set import kld_sample_size, systematic_resample, wrap
from uavgnc.nav.scan import ScanParams, make_scan
from uavgnc.sim.arena import BoxObstacle
from uavgnc.sim.sensors.vo import VisualOdometry, VoParams

ALTITUDE_M = 1.5
BAND_M = (ALTITUDE_M - 0.3, ALTITUDE_M + 0.3)
BOUNDS_XY = (-10.0, -5.0, 10.0, 5.0)
# ZED2i on ROG-3, looking forward (pitch 0): optical z = body x, optical x = −body y, optical y = −body z.
R_BC = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
T_BC = Transform(np.array([0.12, 0.0, 0.03]), rotmat_to_quat(R_BC))
HFOV_RAD = math.radians(110.0)
FU_PX = 320.0 / math.tan(HFOV_RAD / 2)  # VGA
UNKNOWN_POLES = (BoxObstacle("p1", (-3.5, -2.5), (0.5, 0.5), 3.0), BoxObstacle("p2", (0.5, 1.5), (0.3, 0.3), 3.0),
                 BoxObstacle("p3", (5.5, 3.5), (0.5, 0.5), 3.0))
# A loop through the free space of LDC 2022 (≥ 0.5 m from every box and net), from the take-off pad at E2.
WAYPOINTS = ((-8.5, 0.5), (-4.0, 0.0), (0.0, -0.8), (1.6, -0.8), (1.6, 2.0), (5.0, 2.0), (5.0, -0.5), (9.0, -0.5),
             (9.0, -4.5), (0.0, -4.5), (0.0, -1.3), (-4.0, 0.2), (-8.5, 0.5))


def box_tuples(boxes) -> list[tuple[float, float, float, float, float, float]]:
    """``sim.arena.BoxObstacle`` → ``nav.marker_localization.Box`` tuples (the caller's conversion)."""
    return [(b.xy_min[0], b.xy_min[1], 0.0, b.xy_max[0], b.xy_max[1], b.height) for b in boxes]


def known_map(resolution_m=0.05) -> OccupancyMap2D:
    return OccupancyMap2D.from_boxes(box_tuples(load_arena("ldc2022").boxes), BAND_M, BOUNDS_XY, resolution_m)


@dataclass
class Flight:
    """Scripted ground truth at ``rate_hz``: straight legs at ``speed`` facing the direction of travel, turns
    in place at ``yaw_rate`` at each waypoint, ``loops`` times round ``WAYPOINTS``, a gentle tilt and height
    wobble. Arrays: ``t`` [s], ``p`` (n, 3) [m], ``q`` (n, 4), ``v_b`` (n, 3) [m/s], ``w_b`` (n, 3) [rad/s]."""

    loops: int = 1
    speed: float = 0.5
    yaw_rate: float = 0.6
    rate_hz: float = 30.0
    hover_s: float = 4.0
    waypoints: tuple = WAYPOINTS
    t: np.ndarray = field(init=False)
    p: np.ndarray = field(init=False)
    q: np.ndarray = field(init=False)
    yaw: np.ndarray = field(init=False)
    v_b: np.ndarray = field(init=False)
    w_b: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        dt = 1.0 / self.rate_hz
        wp = [np.array(w, float) for w in self.waypoints]
        pts, yaws = [wp[0]] * int(self.hover_s * self.rate_hz), [0.0] * int(self.hover_s * self.rate_hz)
        yaw = 0.0
        for _ in range(self.loops):
            for a, b in itertools.pairwise(wp):
                heading = math.atan2(b[1] - a[1], b[0] - a[0])
                turn = wrap_angle(heading - yaw)
                for k in range(1, int(abs(turn) / (self.yaw_rate * dt)) + 1):
                    pts.append(a)
                    yaws.append(yaw + math.copysign(k * self.yaw_rate * dt, turn))
                yaw = yaw + turn
                n = max(1, int(np.linalg.norm(b - a) / (self.speed * dt)))
                for k in range(1, n + 1):
                    pts.append(a + (b - a) * k / n)
                    yaws.append(yaw)
        n = len(pts)
        self.t = np.arange(n) * dt
        xy = np.array(pts)
        z = ALTITUDE_M + 0.05 * np.sin(0.3 * self.t)
        self.p = np.column_stack([xy, z])
        self.yaw = np.unwrap(np.array(yaws))
        roll, pitch = 0.03 * np.sin(0.5 * self.t), 0.04 * np.sin(0.7 * self.t + 1.0)
        self.q = np.array([euler_to_quat(r, pp, y) for r, pp, y in zip(roll, pitch, self.yaw, strict=True)])
        v_w = np.gradient(self.p, dt, axis=0)
        self.v_b = np.array([quat_to_rotmat(q).T @ v for q, v in zip(self.q, v_w, strict=True)])
        self.w_b = np.column_stack([np.zeros(n), np.zeros(n), np.gradient(self.yaw, dt)])
        self.p_vo, self.q_vo = self.p, self.q

    def kidnap(self, k_from: int, k_to: int) -> None:
        """At ``k_from`` the drone is carried to where it would be at ``k_to`` and flies on from there; the VO
        sees nothing: its input (``truth_vo``) continues smoothly from the pose at ``k_from − 1``."""
        keep = np.r_[0:k_from, k_to:len(self.t)]
        a, b = k_from - 1, k_to
        dpsi = self.yaw[a] - self.yaw[b]
        c, s = math.cos(dpsi), math.sin(dpsi)
        p_vo = self.p.copy()
        p_vo[k_to:, :2] = (self.p[k_to:, :2] - self.p[b, :2]) @ np.array([[c, s], [-s, c]]) + self.p[a, :2]
        q_vo = self.q.copy()
        q_vo[k_to:] = [quat_mul(euler_to_quat(0.0, 0.0, dpsi), q) for q in self.q[k_to:]]
        self.p, self.q, self.yaw = self.p[keep], self.q[keep], self.yaw[keep]
        self.v_b, self.w_b, self.p_vo, self.q_vo = self.v_b[keep], self.w_b[keep], p_vo[keep], q_vo[keep]
        self.t = np.arange(len(keep)) / self.rate_hz

    def __len__(self) -> int:
        return len(self.t)

    def t_us(self, k: int) -> int:
        return round(self.t[k] * 1e6)

    def truth(self, k: int) -> Odometry:
        return Odometry(self.t_us(k), self.p[k], self.q[k], self.v_b[k], self.w_b[k])

    def truth_vo(self, k: int) -> Odometry:
        """What the VO is fed: the truth, or after a ``kidnap`` the pose the odometry believes."""
        return Odometry(self.t_us(k), self.p_vo[k], self.q_vo[k], self.v_b[k], self.w_b[k])

    def pose2d(self, k: int) -> np.ndarray:
        return np.array([self.p[k, 0], self.p[k, 1], wrap_angle(self.yaw[k])])


class World:
    """The true world: the arena boxes plus ``UNKNOWN_POLES``, the nets as thin 3 m walls and the floor."""

    def __init__(self, rng: np.random.Generator, poles=UNKNOWN_POLES, n_cols=110, rows_deg=tuple(range(-6, 7)),
                 disparity_sigma_px=0.13, outlier_probability=0.002) -> None:
        arena = load_arena("ldc2022").with_boxes(*poles)
        walls = [(-10.2, -5.2, 0.0, -10.0, 5.2, 3.0), (10.0, -5.2, 0.0, 10.2, 5.2, 3.0),
                 (-10.2, -5.2, 0.0, 10.2, -5.0, 3.0), (-10.2, 5.0, 0.0, 10.2, 5.2, 3.0)]
        self.boxes = np.array(box_tuples(arena.boxes) + walls)
        self.rng = rng
        az = (np.arange(n_cols) + 0.5) / n_cols * HFOV_RAD - HFOV_RAD / 2
        el = np.radians(np.asarray(rows_deg, float))
        A, E = np.meshgrid(az, el)
        # Optical-frame rays with unit depth: x right (−azimuth), y down (−elevation).
        self.rays_c = np.column_stack([-np.tan(A).ravel(), -np.tan(E).ravel() / np.cos(A).ravel(),
                                       np.ones(A.size)])
        self.sigma_d = disparity_sigma_px
        self.p_out = outlier_probability

    def cloud(self, t_us: int, p_MB: np.ndarray, q_MB: np.ndarray, max_depth_m: float = 20.0) -> PointCloud:
        """A noisy stereo cloud in the ZED optical frame from the true pose (ray casting, slab method)."""
        R = quat_to_rotmat(q_MB) @ R_BC
        o = p_MB + quat_to_rotmat(q_MB) @ T_BC.translation
        d = self.rays_c @ R.T  # world directions, unit depth
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            lo = (self.boxes[None, :, :3] - o) * inv[:, None, :]
            hi = (self.boxes[None, :, 3:] - o) * inv[:, None, :]
        t0 = np.nanmax(np.minimum(lo, hi), axis=2)
        t1 = np.nanmin(np.maximum(lo, hi), axis=2)
        hit = (t1 >= t0) & (t1 > 0.0)
        t_box = np.where(hit, np.maximum(t0, 0.0), np.inf).min(axis=1)
        with np.errstate(divide="ignore"):
            t_floor = np.where(d[:, 2] < 0.0, -o[2] / d[:, 2], np.inf)
        depth = np.minimum(t_box, t_floor)
        ok = np.isfinite(depth) & (depth > 0.3) & (depth < max_depth_m)
        z = depth[ok]
        disp = FU_PX * 0.12 / z + self.rng.normal(0.0, self.sigma_d, z.size)
        out = self.rng.random(z.size) < self.p_out
        disp[out] = self.rng.uniform(FU_PX * 0.12 / max_depth_m, FU_PX * 0.12 / 0.3, int(out.sum()))
        z = FU_PX * 0.12 / disp
        return PointCloud(t_us, self.rays_c[ok] * z[:, None], "zed_optical_frame")


def drifting_vo(rng, k2_scale=1.0, yaw_sigma_deg_600s=3.0) -> VisualOdometry:
    """The §3.5.3 VO (RRW ``K²`` scaled by ``k2_scale``) with a per-run yaw drift rate σ of
    ``yaw_sigma_deg_600s`` degrees per 600 s."""
    axis = AxisErrorModel(k_m_per_sqrt_s=math.sqrt(8.59e-5 * k2_scale))
    yaw = YawDriftModel(rate_sigma_rad_s=math.radians(yaw_sigma_deg_600s) / 600.0)
    return VisualOdometry(VoParams(error=VoErrorModel(axis, axis, axis, yaw=yaw), latency_s=0.0), rng)


def odom_pose2d(o: Odometry) -> np.ndarray:
    return np.array([o.position[0], o.position[1], yaw_of_quat(o.orientation)])


def run_amcl(amcl: Amcl, flight: Flight, world: World, vo: VisualOdometry, k0=0, k1=None, cloud_every=15,
             scan_params=None, on_step=None):
    """Drive ``amcl`` with VO odometry and 2 Hz clouds over ``flight[k0:k1]``; returns (t, error xy, yaw err)."""
    k1 = len(flight) if k1 is None else k1
    scan_params = scan_params or ScanParams(z_band_m=BAND_M)
    out_t, out_e, out_y = [], [], []
    for k in range(k0, k1):
        truth = flight.truth(k)
        o = vo.measure(flight.truth_vo(k))
        if o is None or k % cloud_every:
            continue
        cloud = world.cloud(truth.t_us, truth.position, truth.orientation)
        scan = make_scan(cloud, T_BC, o.orientation, float(truth.position[2]), scan_params)
        amcl.update(odom_pose2d(o), scan)
        if on_step is not None:
            on_step(k, amcl)
        est = amcl.estimate
        # Current map pose: the estimate moved by the odometry since the update (as nav2 publishes map→odom).
        out_t.append(flight.t[k])
        out_e.append(est.xy - flight.p[k, :2] if np.allclose(est.odom_pose, odom_pose2d(o)) else
                     moved(est, odom_pose2d(o)) - flight.p[k, :2])
        out_y.append(wrap_angle(est.yaw + wrap_angle(odom_pose2d(o)[2] - est.odom_pose[2]) - flight.yaw[k]))
    return np.array(out_t), np.array(out_e), np.array(out_y)


def moved(est, odom_now) -> np.ndarray:
    """Map position now from the AMCL estimate and the odometry increment since."""
    d = odom_now[:2] - est.odom_pose[:2]
    c, s = math.cos(est.yaw - est.odom_pose[2]), math.sin(est.yaw - est.odom_pose[2])
    return est.xy + np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])


# --- map, likelihood field, scan ---------------------------------------------------------------------------


def test_map_rasterises_the_boxes_in_the_band_and_the_nets():
    grid = known_map()
    assert grid.shape == (420, 220)
    # b7 (1.0 m high) lies below the 1.2–1.8 m band, b3 (1.5 m) meets it, b2 (3 m) too.
    assert not grid.is_occupied([[7.0, 2.0]])[0]
    assert grid.is_occupied([[-2.0, 1.0], [-6.0, -3.0]]).all()
    assert grid.is_occupied([[10.1, 0.0], [0.0, -5.1], [-10.3, 4.9]]).all()  # outside the nets
    assert not grid.is_occupied([[9.9, 0.0], [-8.5, 0.5]]).any()
    f = LikelihoodField(grid, LikelihoodFieldParams(z_max_m=8.0))
    # The cell of (−0.5, 1.0) has its centre 0.525 m east of b3's east face (x = −1).
    d = f.distance_m[tuple(grid.cells_of([[-0.5, 1.0]])[0])]
    assert d == pytest.approx(0.525, abs=1e-9)
    lp = f.params.log_density([0.0, 0.2, 5.0])
    assert lp[0] == pytest.approx(math.log(0.5 / (math.sqrt(2 * math.pi) * 0.2) + 0.5 / 8.0))
    assert lp[2] == pytest.approx(math.log(0.5 * math.exp(-0.5 * 100) / (math.sqrt(2 * math.pi) * 0.2) + 0.5 / 8.0))
    assert f.log_likelihood_at([[-30.0, 0.0]])[0] == pytest.approx(f.log_off_map)
    poses = f.sample_free_poses(2000, np.random.default_rng(0))
    assert f.distance_m[tuple(grid.cells_of(poses[:, :2]).T)].min() > 0.3


def test_scan_keeps_the_band_and_finds_the_walls_through_the_tilt():
    """Hover at (−4, 0) facing east with 5° pitch and 4° roll: the scan beams end on the mapped obstacles within
    the stereo noise, the floor and the 1 m box b7 never enter, bad points are dropped."""
    world = World(np.random.default_rng(1), poles=())
    grid = known_map()
    f = LikelihoodField(grid)
    q = euler_to_quat(math.radians(4.0), math.radians(5.0), 0.3)
    p = np.array([-4.0, 0.0, 1.5])
    cloud = world.cloud(0, p, q)
    pts = np.vstack([cloud.points, [[np.nan, 0.0, 1.0], [0.0, 0.0, np.inf]]])
    scan = make_scan(PointCloud(0, pts, "zed_optical_frame"), T_BC, q, 1.5, ScanParams(z_band_m=BAND_M))
    assert scan.n_valid >= 45
    ends = scan.endpoints()
    c, s = math.cos(0.3), math.sin(0.3)
    xy = p[:2] + ends @ np.array([[c, s], [-s, c]])
    d = f.distance_m[tuple(grid.cells_of(xy).T)]
    print(f"scan: {scan.n_valid} beams, end-point distance to the map median {np.median(d):.3f} max {d.max():.3f} m")
    assert np.median(d) < 0.06 and np.quantile(d, 0.9) < 0.2
    # Level flight straight at the 1 m box b7 from 3 m: nothing in the band (the wall behind it is seen).
    scan_b7 = make_scan(world.cloud(0, np.array([3.5, 2.0, 1.5]), euler_to_quat(0, 0, 0)), T_BC,
                        euler_to_quat(0, 0, 0), 1.5, ScanParams(z_band_m=BAND_M, angle_min_rad=-0.1,
                                                                 angle_max_rad=0.1, n_beams=2))
    np.testing.assert_allclose(scan_b7.ranges_m, 10.0 - 3.5, atol=0.5)


def ml_offsets(field: LikelihoodField, scan_params: ScanParams, seed=7, step_m=0.01):
    """Along-heading offset [m] of the likelihood maximum from the true pose, for scans along the flight."""
    rng = np.random.default_rng(seed)
    flight, world = Flight(loops=1), World(rng)
    amcl = Amcl(AmclParams(), field, rng)
    offs = np.arange(-0.3, 0.3 + 1e-9, step_m)
    out = []
    for k in range(200, len(flight), 150):
        truth, (x, y, yaw) = flight.truth(k), flight.pose2d(k)
        scan = make_scan(world.cloud(truth.t_us, truth.position, truth.orientation), T_BC, truth.orientation,
                         float(truth.position[2]), scan_params)
        if scan.n_valid < 10:
            continue
        amcl.particles = np.column_stack([x + offs * math.cos(yaw), y + offs * math.sin(yaw), np.full(offs.size, yaw)])
        out.append(offs[np.argmax(amcl.log_likelihoods(scan))])
    return np.array(out)


def test_two_sided_field_and_surface_median_remove_the_pull_toward_walls():
    """With the stereo noise the textbook field (0 inside obstacles) and the nearest return per beam put the
    likelihood maximum ahead of the true pose, toward the walls the camera sees; ours does not."""
    grid = known_map()
    ours = ml_offsets(LikelihoodField(grid), ScanParams(z_band_m=BAND_M))
    textbook = ml_offsets(LikelihoodField(grid, LikelihoodFieldParams(two_sided=False)),
                          ScanParams(z_band_m=BAND_M, beam_statistic="nearest", min_points_per_beam=1))
    print(f"likelihood maximum ahead of the truth: ours {ours.mean():+.3f} m, textbook {textbook.mean():+.3f} m "
          f"({ours.size} scans)")
    assert ours.size >= 15
    assert abs(ours.mean()) < 0.03
    assert textbook.mean() > 0.15


def test_kld_bound_and_low_variance_resampling():
    # Fox (2003) with ε = 0.05, δ = 0.01: 10 bins need 217 samples, 50 bins 750.
    z = 2.3263478740408408
    np.testing.assert_array_equal(kld_sample_size([10, 50], 0.05, z), [217, 750])
    assert np.isinf(kld_sample_size([1], 0.05, z)[0])
    rng = np.random.default_rng(3)
    w = rng.random(200)
    w /= w.sum()
    idx = systematic_resample(w, 10_000, rng)
    counts = np.bincount(idx, minlength=200)
    assert np.all(np.abs(counts - 10_000 * w) <= 1.0 + 1e-9)  # low variance: within one copy of the mean


@pytest.mark.parametrize("model", ["omni", "diff"])
def test_motion_model_moments(model):
    """A 1 m forward step with a 0.2 rad turn from a point cloud: mean motion and noise grow as the αs say."""
    grid = known_map(0.1)
    params = AmclParams(min_particles=20_000, max_particles=20_000, motion_model=model, alpha1=0.05, alpha2=0.02,
                        alpha3=0.04, alpha4=0.01, alpha5=0.03)
    amcl = Amcl(params, LikelihoodField(grid), np.random.default_rng(4))
    amcl.initialise((0.0, 0.0, 0.5), np.zeros((3, 3)), odom_pose=(2.0, 1.0, 0.0))
    amcl.update((2.0 + 1.0, 1.0, 0.2), None)
    q = amcl.particles
    mean_yaw = math.atan2(np.mean(np.sin(q[:, 2])), np.mean(np.cos(q[:, 2])))
    assert mean_yaw == pytest.approx(0.7, abs=0.005)
    # Forward 1 m in the particle's own heading (0.5 rad).
    if model == "omni":
        np.testing.assert_allclose(q[:, :2].mean(axis=0), [math.cos(0.5), math.sin(0.5)], atol=0.01)
        along = q[:, 0] * math.cos(0.5) + q[:, 1] * math.sin(0.5)
        across = -q[:, 0] * math.sin(0.5) + q[:, 1] * math.cos(0.5)
        assert np.std(along) == pytest.approx(math.sqrt(0.04 + 0.05 * 0.04), rel=0.05)
        assert np.std(across) == pytest.approx(math.sqrt(0.05 * 0.04 + 0.03), rel=0.05)
        assert np.std(wrap(q[:, 2] - 0.7)) == pytest.approx(math.sqrt(0.01 * 0.04 + 0.02), rel=0.05)
    else:
        assert np.std(wrap(q[:, 2] - 0.7)) == pytest.approx(math.sqrt(0.02 + 0.05 * 0.04 + 0.02), rel=0.05)
        r = np.hypot(q[:, 0], q[:, 1])
        assert np.mean(r) == pytest.approx(1.0, abs=0.01)
        assert np.std(r) == pytest.approx(math.sqrt(0.04 + 0.01 * 0.04), rel=0.05)
    assert amcl.counts.motion_only == 1 and amcl.counts.updates == 0


# --- convergence and recovery ------------------------------------------------------------------------------


def test_converges_from_a_pose_spread():
    """Started 1.1 m and 12° off with σ = 1 m, 0.25 rad: within 20 s of flight the error is < 0.3 m and stays
    small; the KLD set shrinks from 2000 to a few hundred once localised."""
    rng = np.random.default_rng(10)
    flight = Flight(loops=1)
    world, vo = World(rng), drifting_vo(rng)
    amcl = Amcl(AmclParams(), LikelihoodField(known_map()), rng)
    p0 = flight.pose2d(0)
    amcl.initialise(p0 + np.array([0.9, -0.6, 0.2]), np.diag([1.0, 1.0, 0.25**2]))
    t, e, ey = run_amcl(amcl, flight, world, vo, k1=int(90 * flight.rate_hz))
    err = np.hypot(e[:, 0], e[:, 1])
    late = t > 20.0
    rmse = math.sqrt(np.mean(err[late] ** 2))
    print(f"AMCL from a spread: error at start {err[0]:.2f} m, RMSE after 20 s {rmse:.3f} m, max {err[late].max():.2f}"
          f" m, yaw RMSE {math.degrees(math.sqrt(np.mean(ey[late] ** 2))):.1f} deg, set sizes "
          f"{amcl.counts.set_sizes[0]} -> {int(np.median(amcl.counts.set_sizes[-20:]))}")
    assert rmse < 0.20 and err[late].max() < 0.5
    assert math.sqrt(np.mean(ey[late] ** 2)) < math.radians(4.0)
    assert np.median(amcl.counts.set_sizes[-20:]) < 1000
    est = amcl.estimate
    assert est.sigma_xy_m < 0.5 and est.cluster_weight > 0.9


def kidnapped_run(seed: int, **amcl):
    """Localised flight, kidnapped at 40 s to the pose of 85 s (6–10 m away, another heading), 100 s more."""
    rng = np.random.default_rng(seed)
    flight = Flight(loops=2)
    k_from = int(40 * flight.rate_hz)
    flight.kidnap(k_from, int(85 * flight.rate_hz))
    world, vo = World(rng), drifting_vo(rng)
    amcl_f = Amcl(AmclParams(**amcl), LikelihoodField(known_map()), rng)
    amcl_f.initialise(flight.pose2d(0), np.diag([0.05**2, 0.05**2, 0.02**2]))
    t, e, _ = run_amcl(amcl_f, flight, world, vo, k1=int(140 * flight.rate_hz))
    err = np.hypot(e[:, 0], e[:, 1])
    t_k = flight.t[k_from]
    lost = np.nonzero((t >= t_k) & (err > 0.5))[0]
    t_recovered = t[lost[-1]] - t_k if len(lost) else 0.0
    return amcl_f, t - t_k, err, t_recovered


@pytest.mark.parametrize("seed", [1, 2])
def test_recovers_after_a_kidnap_with_random_particles(seed):
    """Augmented MCL (α_slow 0.001, α_fast 0.1) injects random poses when the scans stop fitting and relocalises
    within a minute; without the recovery the filter stays lost."""
    amcl, t, err, t_rec = kidnapped_run(seed)
    before, late = t < 0, t > t[-1] - 20
    print(f"kidnap seed {seed}: error before {math.sqrt(np.mean(err[before]**2)):.3f} m, just after "
          f"{err[~before][0]:.1f} m, recovered after {t_rec:.1f} s, RMSE last 20 s "
          f"{math.sqrt(np.mean(err[late]**2)):.3f} m, {amcl.counts.injected} particles injected")
    assert math.sqrt(np.mean(err[before] ** 2)) < 0.15
    assert err[~before][0] > 3.0
    assert t_rec < 60.0
    assert math.sqrt(np.mean(err[late] ** 2)) < 0.15
    assert amcl.counts.injected > 1000
    if seed == 1:
        stuck, t, err, t_rec = kidnapped_run(seed, recovery_alpha_slow=0.0, recovery_alpha_fast=0.0)
        print(f"without recovery: error at the end {err[-1]:.1f} m")
        assert stuck.counts.injected == 0 and np.min(err[t > 60.0]) > 1.0


def test_same_seed_same_particles_bit_for_bit():
    def run(seed):
        rng = np.random.default_rng(seed)
        flight, world, vo = Flight(loops=1), World(rng), drifting_vo(rng)
        amcl = Amcl(AmclParams(), LikelihoodField(known_map()), rng)
        amcl.initialise(flight.pose2d(0))
        run_amcl(amcl, flight, world, vo, k1=int(15 * flight.rate_hz))
        return amcl.particles.copy(), amcl.counts.set_sizes

    (a, na), (b, nb), (c, _) = run(3), run(3), run(4)
    assert na == nb and np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_scan_moments_are_the_prior_and_posterior_of_one_particle_set():
    """``scan_moments`` (for the hybrid localization's information increment): None after an initialisation;
    after a scan update the posterior is the estimate's own mean and covariance (no random poses injected yet),
    the prior (after the motion model) is wider, and the filter's draws are those of a run that never reads
    the moments."""
    flight = Flight(loops=1)
    runs = []
    for read in (True, False):
        rng = np.random.default_rng(3)
        world, vo = World(rng), drifting_vo(rng)
        amcl = Amcl(AmclParams(recovery_alpha_slow=0.0, recovery_alpha_fast=0.0), LikelihoodField(known_map()), rng)
        amcl.initialise(flight.pose2d(0), np.diag([0.3**2, 0.3**2, 0.1**2]))
        assert amcl.scan_moments is None
        seen = []

        def on_step(k, a, read=read, seen=seen):
            if read and a.scan_moments is not None:
                seen.append((a.scan_moments, a.estimate))

        run_amcl(amcl, flight, world, vo, k1=int(30 * flight.rate_hz), on_step=on_step)
        runs.append((amcl.particles.copy(), seen))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    seen = runs[0][1]
    assert len(seen) >= 20
    m, est = seen[0]
    np.testing.assert_allclose(m.posterior_mean, [est.x, est.y, est.yaw], atol=1e-12)
    np.testing.assert_allclose(m.posterior_covariance, est.covariance, atol=1e-12)
    np.testing.assert_array_equal(m.odom_pose, est.odom_pose)
    shrink = [np.trace(s.posterior_covariance[:2, :2]) / np.trace(s.prior_covariance[:2, :2]) for s, _ in seen]
    assert np.median(shrink) < 0.8  # the scans inform
    assert all(1.0 <= s.ess_posterior <= s.ess_prior <= s.n_particles + 1e-9 for s, _ in seen)
