"""Visual odometry: degradation and dropout at the LDC black wall, yaw drift of a few degrees in 10 minutes,
speed/altitude growth of the RRW (§3.5.4), covariance from the model, the odom frame and latency."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from sensor_helpers import make_engine, run_until

from uavgnc.core.messages import Odometry
from uavgnc.core.rotations import euler_to_quat, quat_to_rotmat, yaw_of_quat
from uavgnc.core.vo_model import RRW_ALTITUDE_GAIN, RRW_SPEED_GAIN, ConditionScaling, VoErrorModel, YawDriftModel
from uavgnc.sim.sensors.suite import SensorConfig, SensorSuite, SensorTopics
from uavgnc.sim.sensors.vo import (
    LDC_BLACK_WALL,
    BoxZone,
    VisualOdometry,
    VoParams,
    rrw_condition_factor,
)

Q_EAST = np.array([1.0, 0.0, 0.0, 0.0])

STEADY = VoErrorModel(conditions=ConditionScaling(enabled=False))  # K independent of speed and altitude


def _truth(t_us, p, q=Q_EAST, v_b=(0.0, 0.0, 0.0)):
    return Odometry(t_us, p, q, v_b, [0.0, 0.0, 0.0])


def test_vo_degrades_then_drops_near_the_black_wall_and_recovers():
    vo = VisualOdometry(VoParams(zones=(LDC_BLACK_WALL,), error=STEADY), np.random.default_rng(1))
    path = [(-6.0, 0.0), (-6.0, -3.0), (-6.0, -4.5), (-6.0, -4.5), (-6.0, 0.0), (4.0, -4.5)]
    out, factors = [], []
    for k, (x, y) in enumerate(path):
        out.append(vo.measure(_truth(33_333 * (k + 1), [x, y, 1.0])))
        factors.append(vo.noise_factor)
    assert factors[0] == 1.0 and out[0] is not None
    assert factors[1] == pytest.approx(3.0)  # 2 m from the wall: halfway between 3 m (×1) and 1 m (×5)
    assert out[1].pose_covariance[0, 0] > 2 * out[0].pose_covariance[0, 0]  # white + RRW step ×9
    assert out[1].twist_covariance[0, 0] == pytest.approx(9 * out[0].twist_covariance[0, 0])
    assert out[2] is None and out[3] is None and not factors[2] < 5.0  # 0.5 m from the wall: tracking lost
    assert out[4] is not None and factors[4] == 1.0  # back in the textured field
    assert out[5] is not None and factors[5] == 1.0  # the south net east of x = −2 is not black


def test_box_zone_and_facing_wall():
    zone = BoxZone((0.0, 0.0, 0.0), (1.0, 1.0, 3.0), noise_factor=2.0, lost=True)
    assert zone.effect(np.array([0.5, 0.5, 1.0]), np.eye(3)) == (2.0, True)
    assert zone.effect(np.array([1.5, 0.5, 1.0]), np.eye(3)) == (1.0, False)
    facing = replace(LDC_BLACK_WALL, min_facing_cos=0.5)
    p = np.array([-6.0, -3.0, 1.0])
    south = quat_to_rotmat(euler_to_quat(0.0, 0.0, -math.pi / 2))
    assert facing.effect(p, south)[0] == pytest.approx(3.0)
    assert facing.effect(p, np.eye(3)) == (1.0, False)  # looking east, along the wall


def test_yaw_drift_is_a_few_degrees_after_ten_minutes():
    params = VoParams(rate_hz=2.0, error=STEADY)  # the drift model does not depend on the rate
    finals = []
    for seed in range(10):
        vo = VisualOdometry(params, np.random.default_rng(seed))
        for k in range(1, 1201):
            m = vo.measure(_truth(500_000 * k, [0.0, 0.0, 1.0]))
        finals.append(math.degrees(yaw_of_quat(m.orientation)))
    finals = np.array(finals)
    assert math.degrees(math.sqrt(vo.yaw_drift_variance(600.0))) == pytest.approx(3.3, abs=0.1)
    assert 1.0 < math.sqrt(np.mean(finals**2)) < 6.0
    assert np.all(np.abs(finals) < 12.0)
    assert m.pose_covariance[5, 5] == pytest.approx(vo.yaw_drift_variance(599.5) + 0.002**2, rel=1e-6)  # since sample 1


def test_rrw_grows_with_speed_and_altitude_as_table_3_2():
    assert math.isclose(RRW_SPEED_GAIN, math.sqrt(0.0037 / 4) / math.sqrt(3 * 8.59e-5))
    assert math.isclose(RRW_ALTITUDE_GAIN, 1.153, abs_tol=1e-3)
    p = VoParams()
    assert rrw_condition_factor(p, 0.2, 1.0) == 1.0
    assert rrw_condition_factor(p, 0.0, 0.3) == 1.0  # clamped below the low levels
    assert rrw_condition_factor(p, 0.6, 2.0) == pytest.approx(1 + RRW_SPEED_GAIN + RRW_ALTITUDE_GAIN)
    assert rrw_condition_factor(p, 0.4, 1.5) == pytest.approx(1 + RRW_SPEED_GAIN / 2 + RRW_ALTITUDE_GAIN / 2)
    assert rrw_condition_factor(p, 3.0, 5.0) == rrw_condition_factor(p, 0.6, 2.0)  # clamped above
    assert rrw_condition_factor(VoParams(error=STEADY), 0.6, 2.0) == 1.0
    # the reported covariance follows: flying fast at 2 m, the RRW part grows ×(4.05)²
    slow = VisualOdometry(VoParams(attitude_noise_rad=0.0), np.random.default_rng(0))
    fast = VisualOdometry(VoParams(attitude_noise_rad=0.0), np.random.default_rng(0))
    for k in range(1, 301):
        a = slow.measure(_truth(100_000 * k, [0.0, 0.0, 1.0]))
        b = fast.measure(_truth(100_000 * k, [0.0, 0.0, 2.0], v_b=(0.6, 0.0, 0.0)))
    k2 = 8.59e-5  # §3.5.3
    assert a.pose_covariance[0, 0] == pytest.approx(k2 * 29.9, rel=0.02)
    assert b.pose_covariance[0, 0] == pytest.approx(k2 * 29.9 * (1 + RRW_SPEED_GAIN + RRW_ALTITUDE_GAIN) ** 2, rel=0.02)


def test_odom_frame_and_map_to_odom_transform():
    params = VoParams(error=replace(STEADY, yaw=YawDriftModel(rate_sigma_rad_s=0.05)))  # exaggerated drift
    vo = VisualOdometry(params, np.random.default_rng(3))
    start = np.array([-9.0, -3.0, 0.2])
    for k in range(1, 200):
        p_m = start + np.array([0.02, 0.01, 0.005]) * k
        q = euler_to_quat(0.0, 0.0, 0.3)
        m = vo.measure(_truth(33_333 * k, p_m, q, v_b=(0.3, -0.1, 0.0)))
    tf = vo.map_to_odom(m.t_us)
    assert (tf.frame_id, tf.child_frame_id) == ("map", "odom")
    R_mo = quat_to_rotmat(tf.rotation)
    np.testing.assert_allclose(R_mo @ m.position + tf.translation, p_m, atol=6e-3)  # white noise σ ≈ 1.1 mm
    assert abs(yaw_of_quat(m.orientation) - (0.3 - vo.yaw_drift_rad)) < 0.01
    assert abs(vo.yaw_drift_rad) > math.radians(5)  # the drift is visible at this exaggerated rate
    np.testing.assert_allclose(m.linear_velocity_body, [0.3, -0.1, 0.0], atol=0.1)
    assert (m.frame_id, m.child_frame_id) == ("odom", "base_link")


def test_vo_in_the_suite_has_its_rate_and_latency():
    e = make_engine("rog2")
    suite = SensorSuite(e, SensorConfig(imu=None, vo=VoParams()), seed=2)
    delivered = []
    out = suite.step(0)
    while e.time_us < 1_000_000:
        e.advance(e.time_us, e.time_us + 1000)
        delivered += [(e.time_us, m) for _, m in suite.step(e.time_us)]
    assert out == []
    assert all(t - m.t_us == 50_000 for t, m in delivered)
    stamps = np.array([m.t_us for _, m in delivered])
    assert np.all(np.diff(stamps) >= 33_000) and np.all(np.diff(stamps) <= 34_000)
    assert suite.rates_hz["vo"] == pytest.approx(30.0, rel=1e-4)
    assert len(run_until(e, suite, 1_100_000)) == 3
    assert suite.map_to_odom(e.time_us).child_frame_id == "odom"
    assert SensorTopics.VO == "/zed/odom"
