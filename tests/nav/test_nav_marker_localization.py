"""§4.3.2 marker-map localization KF: convergence, consistency, obstacles, the §4.3.7 weakness and its fix."""

from __future__ import annotations

import logging
import math

import numpy as np
import pytest
from scipy.stats import chi2

from uavgnc.core.detections import MarkerDetection, PoseWithCovariance
from uavgnc.core.messages import Odometry, Range
from uavgnc.core.rotations import euler_to_quat, quat_to_rotmat, rotmat_to_quat
from uavgnc.core.transforms import Transform
from uavgnc.nav.marker_localization import (
    MarkerLocalizer,
    MarkerLocalizerParams,
    ground_height,
    marker_positions_on_boxes,
)

# Downward camera: optical z along body −z, x along body −y.
R_BC = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
T_BC = Transform(np.array([0.05, 0.0, -0.05]), rotmat_to_quat(R_BC))
CAMS = {"down_optical": T_BC}
CORNERS = np.zeros((4, 2))
BOXES = [(2.0, 2.0, 0.0, 3.0, 3.0, 0.7), (6.0, 1.0, 0.0, 7.0, 2.0, 2.0)]


def odom(t_us: int, p_OB, q=None) -> Odometry:
    q = np.array([1.0, 0, 0, 0]) if q is None else q
    return Odometry(t_us, np.asarray(p_OB, float), q, np.zeros(3), np.zeros(3))


def marker_det(t_us, mid, t_MT, p_MB, q_MB, rng, sigma):
    """Synthetic ArUco reading of eq. 4.14 with Gaussian noise σ."""
    T_CB = T_BC.inverse()
    y = quat_to_rotmat(T_CB.rotation) @ (quat_to_rotmat(q_MB).T @ (t_MT - p_MB)) + T_CB.translation
    y = y + rng.normal(0.0, sigma, 3)
    cov = np.eye(6) * sigma**2
    return MarkerDetection(t_us, mid, CORNERS, "DICT_4X4_50", "down_optical", PoseWithCovariance(y, [1, 0, 0, 0], cov))


def range_msg(t_us, r):
    return Range(t_us, r, 0.05, 12.0, 0.05, "range_link")


PADS_XY = {1: (0.5, 0.5), 2: (4.5, 4.0), 3: (2.5, 2.5), 4: (6.5, 1.5), 5: (8.0, 5.0), 6: (1.0, 5.5),
           7: (4.5, 1.0), 8: (8.5, 2.5)}


def flight(rng, duration_s=120.0, psd=1e-3, boxes=BOXES, markers=None, marker_sigma=0.03, alt_sigma=0.03,
           known_map=True, params=None, drift_rate=(0.0, 0.0, 0.0), true_psd=None):
    """Back-and-forth flight at 2.5–3.1 m over ``boxes`` with a VO drifting as a ramp ``drift_rate`` [m/s] plus
    a random walk of PSD ``true_psd`` (default ``psd``); returns filter, map-position and VO error series."""
    true_psd = psd if true_psd is None else true_psd
    markers = markers if markers is not None else marker_positions_on_boxes(PADS_XY, boxes)
    params = params or MarkerLocalizerParams(drift_psd_xy=psd, drift_psd_z=psd, altimeter_sigma_m=alt_sigma)
    b0 = np.array([0.3, -0.2, 0.1])
    kf = MarkerLocalizer(params, markers, CAMS, boxes if known_map else (), initial_bias=(0, 0, 0), t_us=0)
    b_true = b0.copy()
    dt = 0.05
    err, vo_err = [], []
    flight.over_obstacle = 0
    for k in range(1, int(duration_s / dt)):
        t = k * dt
        t_us = round(t * 1e6)
        b_true = b_true + rng.normal(0.0, math.sqrt(true_psd * dt), 3) + np.asarray(drift_rate) * dt
        s = (t / 30.0) % 2.0
        s = s if s <= 1.0 else 2.0 - s
        p_MB = np.array([9.0 * s, 3.0 + 2.5 * math.sin(0.2 * t), 2.8 + 0.3 * math.sin(0.05 * t)])
        q = euler_to_quat(0.03 * math.sin(t), 0.03 * math.cos(0.7 * t), 0.1 * t)
        o = odom(t_us, p_MB - b_true, q)
        # Altimeter along body −z: slant range to the ground or an obstacle top under the drone.
        g = ground_height(boxes, p_MB[0], p_MB[1])
        flight.over_obstacle += g > 0.0
        r = (p_MB[2] - g) / quat_to_rotmat(q)[2, 2] + rng.normal(0.0, alt_sigma)
        kf.update_range(range_msg(t_us, r), o)
        if k % 3 == 0:
            for mid, t_MT in markers.items():
                if np.hypot(*(t_MT[:2] - p_MB[:2])) < 1.5 and p_MB[2] - t_MT[2] > 0.5:
                    kf.update_marker(marker_det(t_us, mid, t_MT, p_MB, q, rng, marker_sigma), o)
        err.append(kf.map_position(o) - p_MB)
        vo_err.append(np.asarray(o.position) - p_MB)
    return kf, np.array(err), np.array(vo_err), b_true


def test_converges_from_drifting_odometry_over_mapped_obstacles():
    kf, err, vo_err, b_true = flight(np.random.default_rng(1), psd=1e-3, drift_rate=(0.01, -0.008, 0.004),
                                      true_psd=2e-4)
    late = err[len(err) // 4:]
    rmse_h = math.sqrt(np.mean(np.sum(late[:, :2] ** 2, axis=1)))
    rmse_v = math.sqrt(np.mean(late[:, 2] ** 2))
    vo_h = math.sqrt(np.mean(np.sum(vo_err[:, :2] ** 2, axis=1)))
    print(f"loc rmse h {rmse_h:.3f} v {rmse_v:.3f} vo {vo_h:.3f} counts {kf.counts}")
    assert vo_h > 0.3  # the drift it corrects
    assert rmse_h < 0.10, rmse_h
    assert rmse_v < 0.05, rmse_v
    assert np.linalg.norm(kf.bias - b_true) < 0.12
    assert kf.counts.markers_used == set(PADS_XY)  # including pads on the 0.7 m and 2 m obstacle tops
    # With the obstacle map the altimeter over the boxes is explained, so almost nothing is rejected.
    assert kf.counts.range_rejected < 0.1 * kf.counts.range_accepted
    tf = kf.transform()
    assert (tf.frame_id, tf.child_frame_id) == ("map", "odom")
    np.testing.assert_allclose(tf.translation, kf.bias)


def test_without_obstacle_map_readings_over_obstacles_are_rejected_and_counted():
    boxes = [(3.0, -1.0, 0.0, 5.5, 7.0, 0.7), (7.0, -1.0, 0.0, 9.5, 7.0, 1.2)]
    kf_map, _err_map, _, _ = flight(np.random.default_rng(2), duration_s=60.0, boxes=boxes)
    kf, err, _, _ = flight(np.random.default_rng(2), duration_s=60.0, boxes=boxes, known_map=False)
    n_over = flight.over_obstacle
    n = kf.counts.range_rejected + kf.counts.range_accepted
    print(f"over obstacles {n_over}/{n}; rejected with map {kf_map.counts.range_rejected}, "
          f"without {kf.counts.range_rejected}")
    assert n_over > 0.3 * n
    assert kf_map.counts.range_rejected < 0.08 * n  # the gate's own 5 % plus box edges
    assert kf.counts.range_rejected >= 0.95 * n_over
    assert math.sqrt(np.mean(err[len(err) // 4:, 2] ** 2)) < 0.10


def test_nees_consistent_over_monte_carlo():
    """Average NEES of b_MO at the end of 40 runs lies inside the two-sided 95 % χ² band (3·40 dof)."""
    runs, nees = 40, []
    for seed in range(runs):
        kf, _, _, b_true = flight(np.random.default_rng(100 + seed), duration_s=15.0, boxes=[], psd=2e-3)
        e = kf.bias - b_true
        nees.append(float(e @ np.linalg.solve(kf.P, e)))
    lo, hi = chi2.ppf([0.025, 0.975], 3 * runs) / runs
    print(f"marker KF mean NEES {np.mean(nees):.2f} in [{lo:.2f}, {hi:.2f}]")
    assert lo <= np.mean(nees) <= hi, (np.mean(nees), lo, hi)


def hover_over_unmapped_obstacle(params, hover_s=60.0):
    """Hover at 1.5 m over an unmapped 0.7 m box with no marker in view; the VO does not drift."""
    kf = MarkerLocalizer(params, {1: (0.0, 0.0, 0.0)}, CAMS, (), t_us=0)
    kf.P = np.eye(3) * 0.02**2
    z_err, passed = [], 0
    for k in range(1, int(hover_s * 20)):
        t_us = k * 50_000
        o = odom(t_us, (2.5, 2.5, 1.5))
        res = kf.update_range(range_msg(t_us, 1.5 - 0.7), o)
        passed += res.accepted
        z_err.append(kf.map_position(o)[2] - 1.5)
    return kf, np.array(z_err), passed


def test_section_4_3_7_weakness_reproduced_and_fixed():
    thesis = MarkerLocalizerParams(drift_psd_z=1e-2, altimeter_gate_sigma_max_m=math.inf)
    kf, z_err, passed = hover_over_unmapped_obstacle(thesis)
    # After ~13 s of rejections P_zz ≥ 0.7²/χ² − R_l: the wrong reading passes and the estimate drops 0.7 m.
    assert passed > 0
    assert z_err.min() < -0.6
    fixed = MarkerLocalizerParams(drift_psd_z=1e-2)  # gate against σ_z bounded to 0.2 m
    kf, z_err, passed = hover_over_unmapped_obstacle(fixed)
    assert passed == 0
    assert np.abs(z_err).max() < 1e-9
    assert kf.counts.range_rejected == len(z_err)
    # Back over the floor, readings are accepted again and the (large) P_zz collapses.
    o = odom(61_000_000, (0.5, 0.5, 1.5))
    assert kf.update_range(range_msg(61_000_000, 1.5), o).accepted
    assert kf.P[2, 2] < 0.03**2


def hover_through_a_vo_jump(params, jump_m=0.5, hover_s=40.0):
    """Hover over pad 1 with the downward camera; at 20 s the VO jumps ``jump_m`` east (far faster than the
    filter's W allows). Returns the filter and the horizontal map-position error series at 20 Hz."""
    rng = np.random.default_rng(5)
    t_MT = np.array([0.5, 0.5, 0.0])
    kf = MarkerLocalizer(params, {1: t_MT}, CAMS, (), initial_bias=(0, 0, 0), t_us=0)
    p_MB, q = np.array([0.5, 0.5, 1.5]), np.array([1.0, 0, 0, 0])
    err = []
    for k in range(1, int(hover_s * 20)):
        t_us = k * 50_000
        b = np.array([jump_m if k >= 400 else 0.0, 0.0, 0.0])
        o = odom(t_us, p_MB - b)
        kf.update_marker(marker_det(t_us, 1, t_MT, p_MB, q, rng, 0.02), o)
        err.append(np.linalg.norm(kf.map_position(o)[:2] - p_MB[:2]))
    return kf, np.array(err)


def test_markers_rejected_after_a_vo_jump_are_reacquired():
    """An over-confident filter rejects every marker after a VO jump for tens of seconds (P must first grow by
    W·t until the χ² gate lets the 0.5 m innovation through); the re-acquisition widens P after 1 s of
    rejections and the next marker corrects the jump."""
    kf, err = hover_through_a_vo_jump(MarkerLocalizerParams(marker_reacquire_s=math.inf))
    assert err[390] < 0.02 and kf.counts.marker_reacquired == 0
    assert err[400 + 200] > 0.45  # 10 s after the jump, still rejecting
    assert kf.counts.marker_rejected > 200
    kf, err = hover_through_a_vo_jump(MarkerLocalizerParams())
    assert kf.counts.marker_reacquired == 1
    assert np.all(err[400 + 25:] < 0.03)  # corrected 1.25 s after the jump, and stays so
    assert kf.counts.marker_rejected < 25


YAW_DRIFT_RAD_S = math.radians(3.0) / 120.0


def rotated_vo_flight(params, yaw_rate_rad_s=YAW_DRIFT_RAD_S, duration_s=240.0):
    """Pad-to-pad legs (pads 6 m apart, hovers over them) on a VO whose frame turns at ``yaw_rate_rad_s`` (the
    ZED's heading drift, Fig. 4.7, here 3° in 120 s) and whose origin drifts slowly; returns the filter, the
    horizontal map-position errors and the true heading drift."""
    rng = np.random.default_rng(11)
    pads = {1: np.array([0.0, 0.0, 0.0]), 2: np.array([6.0, 0.0, 0.0]), 3: np.array([6.0, 6.0, 0.0]),
            4: np.array([0.0, 6.0, 0.0])}
    kf = MarkerLocalizer(params, pads, CAMS, (), initial_bias=(0, 0, 0), t_us=0)
    corners = [pads[k][:2] for k in (1, 2, 3, 4)]
    err, dt = [], 0.05
    b = np.zeros(3)
    psi = 0.0
    for k in range(1, int(duration_s / dt)):
        t = k * dt
        t_us = round(t * 1e6)
        psi = yaw_rate_rad_s * t
        b = b + rng.normal(0.0, math.sqrt(1e-4 * dt), 3)
        leg, s = divmod(t / 20.0, 1.0)  # 20 s per leg: 8 s hover, 12 s flight
        a, c = corners[int(leg) % 4], corners[(int(leg) + 1) % 4]
        xy = a + (c - a) * min(max((s - 0.4) / 0.6, 0.0), 1.0)
        p_MB = np.array([xy[0], xy[1], 1.5])
        q_MB = np.array([1.0, 0, 0, 0])
        R_MO = np.array([[math.cos(psi), -math.sin(psi), 0], [math.sin(psi), math.cos(psi), 0], [0, 0, 1]])
        o = odom(t_us, R_MO.T @ (p_MB - b), rotmat_to_quat(R_MO.T @ quat_to_rotmat(q_MB)))
        if k % 3 == 0:
            for mid, t_MT in pads.items():
                if np.hypot(*(t_MT[:2] - p_MB[:2])) < 1.0:
                    kf.update_marker(marker_det(t_us, mid, t_MT, p_MB, q_MB, rng, 0.02), o)
        err.append(np.linalg.norm(kf.map_position(o)[:2] - p_MB[:2]))
    return kf, np.array(err), psi


def test_estimating_the_heading_drift_removes_the_cross_track_error_between_pads():
    """Beyond Assumption 1: with the VO frame turning by 6° in 240 s, every 6 m leg ends up to 0.6 m off
    across the track with the thesis' translation-only state, corrected only at the next pad; with ψ_MO in the
    state the error between pads stays at a few centimetres and ψ_MO follows the true drift."""
    thesis, err_thesis, _ = rotated_vo_flight(MarkerLocalizerParams(drift_psd_xy=1e-3))
    yawed, err_yaw, psi = rotated_vo_flight(MarkerLocalizerParams(drift_psd_xy=1e-3, estimate_yaw=True))
    late = slice(len(err_yaw) // 2, None)
    assert thesis.yaw_rad == 0.0 and len(thesis.x) == 3
    assert math.degrees(abs(yawed.yaw_rad - psi)) < 1.0  # a ramp: the random walk lags it a little
    assert np.sqrt(np.mean(err_thesis[late] ** 2)) > 3 * np.sqrt(np.mean(err_yaw[late] ** 2))
    assert err_yaw[late].max() < 0.1 < err_thesis[late].max()
    q = yawed.transform().rotation  # the published map → odom edge carries ψ_MO
    assert 2 * math.atan2(q[3], q[0]) == pytest.approx(yawed.yaw_rad)


def test_bad_input_is_logged_rejected_and_filter_stays_finite(caplog):
    rng = np.random.default_rng(3)
    kf = MarkerLocalizer(MarkerLocalizerParams(), {1: (0.0, 0.0, 0.0)}, CAMS, BOXES, t_us=0)
    o = odom(1_000_000, (0.0, 0.0, 1.5))
    good = marker_det(1_000_000, 1, np.zeros(3), np.array([0.0, 0, 1.5]), np.array([1.0, 0, 0, 0]), rng, 0.01)
    assert kf.update_marker(good, o).accepted
    with caplog.at_level(logging.WARNING, logger="uavgnc.nav.marker_localization"):
        bad = [
            kf.update_range(range_msg(1_100_000, math.nan), odom(1_100_000, (0, 0, 1.5))),
            kf.update_range(range_msg(1_200_000, 1.5), odom(1_200_000, (math.nan, 0, 1.5))),
            kf.update_range(range_msg(500_000, 1.5), odom(500_000, (0, 0, 1.5))),  # out of order
            kf.update_range(range_msg(1_300_000, 40.0), odom(1_300_000, (0, 0, 1.5))),  # beyond max range
            kf.update_marker(marker_det(1_400_000, 99, np.zeros(3), np.array([0.0, 0, 1.5]),
                                        np.array([1.0, 0, 0, 0]), rng, 0.01), o),  # unknown id
            kf.update_marker(MarkerDetection(1_500_000, 1, CORNERS, "d", "down_optical",
                                             PoseWithCovariance([math.nan, 0, 1], [1, 0, 0, 0])), o),
            kf.update_marker(MarkerDetection(1_600_000, 1, CORNERS, "d", "front_optical",
                                             PoseWithCovariance([0, 0, 1], [1, 0, 0, 0])), o),  # unknown camera
        ]
    assert not any(r.accepted for r in bad)
    assert kf.counts.invalid == len(bad)
    assert len([r for r in caplog.records if r.levelno == logging.WARNING]) == len(bad)
    assert np.all(np.isfinite(kf.x)) and np.all(np.isfinite(kf.P))
    assert kf.t_us == 1_000_000  # rejected readings do not advance the filter time


def test_params_validation_names_field():
    with pytest.raises(ValueError, match="altimeter_sigma_m"):
        MarkerLocalizerParams(altimeter_sigma_m=0.0)
    with pytest.raises(ValueError, match="gate_probability"):
        MarkerLocalizerParams(gate_probability=1.5)


def test_the_heading_model_jacobian_matches_finite_differences():
    rng = np.random.default_rng(21)
    front = Transform(np.array([0.1, 0.0, 0.05]), rotmat_to_quat(np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0],
                                                                         [0.0, -1.0, 0.0]])))
    kf = MarkerLocalizer(MarkerLocalizerParams(estimate_yaw=True), {3: (2.0, -1.0, 0.0)},
                         {"down_optical": T_BC, "front_optical": front}, ())
    for _ in range(50):
        x = np.concatenate([rng.normal(0.0, 1.0, 3), [rng.uniform(-math.pi, math.pi)]])
        o = odom(0, rng.normal(0.0, 3.0, 3), euler_to_quat(*rng.normal(0.0, 0.2, 2), rng.uniform(-3, 3)))
        for frame in ("down_optical", "front_optical"):
            _, H = kf.marker_model(x, frame, 3, o)
            fd = np.column_stack([(kf.marker_model(x + e, frame, 3, o)[0] - kf.marker_model(x - e, frame, 3, o)[0])
                                  / 2e-6 for e in np.eye(4) * 1e-6])
            np.testing.assert_allclose(H, fd, atol=1e-6)


def test_map_position_covariance_grows_with_the_distance_from_the_odom_origin_under_heading_uncertainty():
    kf = MarkerLocalizer(MarkerLocalizerParams(estimate_yaw=True, initial_yaw_sigma_rad=math.radians(2.0),
                                               initial_sigma_m=0.01), {}, CAMS, ())
    near = kf.map_position_covariance(odom(0, (0.0, 0.0, 1.5)))
    far = kf.map_position_covariance(odom(0, (10.0, 0.0, 1.5)))
    np.testing.assert_allclose(near, np.eye(3) * 1e-4)
    assert far[1, 1] == pytest.approx(1e-4 + (10.0 * math.radians(2.0)) ** 2)  # across the lever arm
    assert far[0, 0] == pytest.approx(1e-4)
    assert kf.yaw_variance == pytest.approx(math.radians(2.0) ** 2)


def test_a_short_burst_of_rejections_after_a_quiet_spell_does_not_reacquire():
    """The re-acquisition needs a run of rejections lasting ``marker_reacquire_s`` without a pause as long."""
    rng = np.random.default_rng(2)
    t_MT = np.array([0.5, 0.5, 0.0])
    kf = MarkerLocalizer(MarkerLocalizerParams(initial_sigma_m=0.02), {1: t_MT}, CAMS, (), t_us=0)
    p_MB, q = np.array([0.5, 0.5, 1.5]), np.array([1.0, 0, 0, 0])
    wrong = p_MB + np.array([0.6, 0.0, 0.0])  # readings as if the drone were 0.6 m off
    o = odom(10_000_000, p_MB)
    assert not kf.update_marker(marker_det(10_000_000, 1, t_MT, wrong, q, rng, 0.01), o).accepted
    for k in range(9):  # 5 s later, 9 outliers within 0.2 s
        t_us = 15_000_000 + k * 25_000
        kf.update_marker(marker_det(t_us, 1, t_MT, wrong, q, rng, 0.01), odom(t_us, p_MB))
    assert kf.counts.marker_reacquired == 0 and kf.counts.marker_rejected == 10
