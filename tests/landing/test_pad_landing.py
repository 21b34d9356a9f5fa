"""The vision-landing maths (thesis Fig. 4.13, §4.3.4): pad geometry, tracking KF, PI, descent, touchdown.

Expected values are derived by hand in each docstring (frames: ENU map, FLU body, optical x right / y down /
z forward; the down camera has its image top toward the front, so x_C = −y_B, y_C = −x_B, z_C = −z_B).
"""

import math

import numpy as np
import pytest

from uavgnc.core.camera_geometry import mount_rotation
from uavgnc.core.rotations import euler_to_quat, rotmat_to_quat
from uavgnc.core.transforms import Transform
from uavgnc.landing.pad_landing import (
    DescentParams,
    MarkerPI,
    MarkerPIParams,
    PadTracker,
    PadTrackerParams,
    TouchdownDetector,
    TouchdownParams,
    descent_setpoint,
    marker_covariance_in_map,
    pad_centre_in_map,
)

DOWN = mount_rotation(0.0, math.pi / 2)


def test_the_down_camera_axes_are_the_ones_the_derivations_assume():
    assert np.allclose(DOWN, [[0, -1, 0], [-1, 0, 0], [0, 0, -1]], atol=1e-12)


def test_pad_centre_of_a_level_drone_heading_north():
    """p_CM = (0.1, 0.2, 1.4): in B (−y_C, −x_C, −z_C) = (−0.2, −0.1, −1.4), plus the mount (0.033, 0, −0.05)
    = (−0.167, −0.1, −1.45); yaw +90° turns (x, y) into (−y, x) = (0.1, −0.167); from p_MB = (1, 2, 1.5) the pad
    centre is (1.1, 1.833, 0.05)."""
    T_BC = Transform((0.033, 0.0, -0.05), rotmat_to_quat(DOWN))
    q = euler_to_quat(0.0, 0.0, math.pi / 2)
    p = pad_centre_in_map((0.1, 0.2, 1.4), T_BC, (1.0, 2.0, 1.5), q)
    assert np.allclose(p, [1.1, 1.833, 0.05], atol=1e-12)


def test_a_rolled_drone_sees_the_pad_below_it_where_it_is():
    """Drone at (0, 0, h) rolled φ about x_B, the pad straight below at the origin: in B the pad is
    R_x(φ)ᵀ (0, 0, −h) = (0, −h sin φ, −h cos φ), so the camera (at the body origin) measures
    p_CM = (h sin φ, 0, h cos φ). Composed with the attitude the pad comes back at the origin; a level-camera
    assumption would put it h sin φ = 0.2605 m off (h = 1.5 m, φ = 10°)."""
    h, phi = 1.5, math.radians(10.0)
    T_BC = Transform(np.zeros(3), rotmat_to_quat(DOWN))
    p_CM = (h * math.sin(phi), 0.0, h * math.cos(phi))
    p = pad_centre_in_map(p_CM, T_BC, (0.0, 0.0, h), euler_to_quat(phi, 0.0, 0.0))
    assert np.allclose(p, 0.0, atol=1e-12)
    naive = pad_centre_in_map(p_CM, T_BC, (0.0, 0.0, h), (1.0, 0.0, 0.0, 0.0))
    assert naive[1] == pytest.approx(-h * math.sin(phi), abs=1e-12)
    assert math.hypot(*naive[:2]) == pytest.approx(0.2605, abs=1e-4)


def test_a_detection_covariance_is_rotated_into_map_axes():
    """Level, heading east: x_M = −y_C, y_M = −x_C, z_M = −z_C, so diag(1, 4, 9)·1e-4 becomes diag(4, 1, 9)·1e-4."""
    T_BC = Transform(np.zeros(3), rotmat_to_quat(DOWN))
    S = marker_covariance_in_map(np.diag([1.0, 4.0, 9.0]) * 1e-4, T_BC, (1.0, 0.0, 0.0, 0.0))
    assert np.allclose(S, np.diag([4.0, 1.0, 9.0]) * 1e-4, atol=1e-15)


def test_pi_step_response_is_kp_plus_ki_k_dt_times_the_error():
    """Constant e: I_k = K_i e k Δt, u_k = (K_p + K_i k Δt) e: with K_p = 0.5, K_i = 0.4 /s, Δt = 0.1 s,
    e = (0.2, −0.1): u_1 = 0.54 e = (0.108, −0.054), u_10 = 0.9 e = (0.18, −0.09)."""
    pi = MarkerPI(MarkerPIParams(kp=0.5, ki=0.4, max_offset_m=1.0))
    e = np.array([0.2, -0.1])
    assert np.allclose(pi.update(e, 0.1), [0.108, -0.054], atol=1e-12)
    for _ in range(9):
        u = pi.update(e, 0.1)
    assert np.allclose(u, [0.18, -0.09], atol=1e-12)


def test_pi_anti_windup_keeps_the_integral_while_saturated_and_lets_it_unwind():
    """Limit 0.3 m, K_p = 0.5: e = (1, 0) saturates at once (K_p e = 0.5), so 50 steps of 0.1 s leave I = 0 and
    u = (0.3, 0). Then e = (−0.1, 0): u = −0.05 − 0.004 = −0.054 at once (a plain integral would hold 2.0 and
    still command +0.3). Unwinding while saturated is allowed: with I = 0.2 (ten 1 s steps of e = 0.05) and
    e = (−1, 0), I becomes 0.16 and u = sat(−0.34) = −0.3."""
    pi = MarkerPI(MarkerPIParams(kp=0.5, ki=0.4, max_offset_m=0.3))
    for _ in range(50):
        u = pi.update((1.0, 0.0), 0.1)
    assert np.allclose(u, [0.3, 0.0]) and np.allclose(pi.integral, 0.0) and pi.saturated
    assert np.allclose(pi.update((-0.1, 0.0), 0.1), [-0.054, 0.0], atol=1e-12)
    pi.reset()
    for _ in range(10):
        pi.update((0.05, 0.0), 1.0)
    assert np.allclose(pi.integral, [0.2, 0.0], atol=1e-12)
    assert np.allclose(pi.update((-1.0, 0.0), 0.1), [-0.3, 0.0], atol=1e-12)
    assert np.allclose(pi.integral, [0.16, 0.0], atol=1e-12)


def test_pi_around_an_ideal_position_loop_removes_the_map_error_with_the_predicted_time_constant():
    """F = 1: p = p̃ + u, e = m − p. With d = m − p̃: (1 + K_p) e = d − I and İ = K_i e, so
    e(t) = d/(1 + K_p) · exp(−t K_i / (1 + K_p)): at t = τ = 3.75 s (K_p = 0.5, K_i = 0.4) e = 0.1/1.5/e = 2.453 cm,
    and no steady-state error (simulated with a 1 ms step and a one-step delay)."""
    pi = MarkerPI(MarkerPIParams(kp=0.5, ki=0.4, max_offset_m=1.0))
    d, dt, u = np.array([0.1, 0.0]), 1e-3, np.zeros(2)
    errors = []
    for _ in range(15000):
        e = d - u  # m − (p̃ + u_{k−1}) with p̃ = 0
        u = pi.update(e, dt)
        errors.append(e[0])
    assert errors[3750] == pytest.approx(0.1 / 1.5 / math.e, rel=0.01)
    assert abs(errors[-1]) < 0.1 / 1.5 * math.exp(-4.0)


def test_descent_ramps_the_position_then_commands_the_velocity():
    """From 1.5 m to the touchdown height 0.1425 m: ramp at 0.4 m/s to 0.1425 + 0.3 = 0.4425 m, reached at
    τ = 1.0575 / 0.4 = 2.644 s; then z free and v_z = −0.3 m/s."""
    p = DescentParams(speed_m_s=0.4, final_height_m=0.3, final_speed_m_s=0.3)
    z, vz = descent_setpoint(1.0, 1.5, 0.1425, p)
    assert z == pytest.approx(1.1) and vz == -0.4
    z, vz = descent_setpoint(2.6, 1.5, 0.1425, p)
    assert z == pytest.approx(0.46) and vz == -0.4
    z, vz = descent_setpoint(2.7, 1.5, 0.1425, p)
    assert math.isnan(z) and vz == -0.3
    z, vz = descent_setpoint(0.0, 0.4, 0.1425, p)  # starting below the ramp's end
    assert math.isnan(z) and vz == -0.3


def test_tracker_averages_equal_detections_and_gates_outliers():
    """H = I, q ≈ 0: the first detection initialises (x = y₁, P = R), the second of the same R gives the mean
    (1.01, 1.99, 0.06) and P = R/2; one 0.49 m off with σ = 1 cm fails the χ² gate; one 1.2 m from the known
    pad is refused outright; three gated-out ones in a row re-initialise the track on the fourth."""
    params = PadTrackerParams(process_psd_m2_s=1e-12, sigma_floor_m=0.0, reset_after_rejections=3)
    tr = PadTracker(params, (1.0, 2.0, 0.0))
    R = np.eye(3) * 1e-4
    assert tr.update(0, (1.0, 2.0, 0.05), R).accepted
    assert tr.update(33_000, (1.02, 1.98, 0.07), R).accepted
    assert np.allclose(tr.position, [1.01, 1.99, 0.06], atol=1e-9)
    assert np.allclose(tr.P, R / 2, atol=1e-12)
    far = tr.update(66_000, (2.2, 2.0, 0.05), R)
    assert not far.accepted and far.reason == "too far from the known pad"
    for k in range(3):
        res = tr.update(100_000 + k, (1.5, 2.0, 0.05), R)
        assert not res.accepted and res.reason == "chi2 gate"
    assert np.allclose(tr.position, [1.01, 1.99, 0.06], atol=1e-9)
    res = tr.update(200_000, (1.5, 2.0, 0.05), R)
    assert res.accepted and res.reason == "initialised"
    assert np.allclose(tr.position, [1.5, 2.0, 0.05])
    assert tr.accepted == 3 and tr.rejected == 4


def test_touchdown_from_the_flight_controller_or_from_a_stall_at_the_pad_height():
    """Hold 1 s in 0.25 s steps: four still updates at the touchdown height → "stalled"; a speed spike restarts
    the count; the flight controller's landed flag wins at once."""
    td = TouchdownDetector(TouchdownParams(height_tolerance_m=0.1, max_vertical_speed_m_s=0.05, hold_s=1.0))
    assert [td.update(0.25, False, 0.15, 0.0, 0.14) for _ in range(3)] == ["", "", ""]
    assert td.update(0.25, False, 0.15, 0.2, 0.14) == ""  # moving
    assert [td.update(0.25, False, 0.15, 0.01, 0.14) for _ in range(4)] == ["", "", "", "stalled"]
    assert td.update(0.25, False, 0.40, 0.0, 0.14) == ""  # stopped too high: not a touchdown
    assert td.update(0.0, True, 1.0, -0.5, 0.14) == "landed"


def test_parameters_name_the_bad_field():
    with pytest.raises(ValueError, match="max_offset_m"):
        MarkerPIParams(max_offset_m=0.0)
    with pytest.raises(ValueError, match="gate_probability"):
        PadTrackerParams(gate_probability=1.0)
    with pytest.raises(ValueError, match="final_speed_m_s"):
        DescentParams(final_speed_m_s=-0.1)
