"""EKF2 external vision as PX4 fuses it (issue 15): at its own time, with its reported noise, in the horizon of the
enabled sources.

Expectations are derived here, not read from the filter: the lag a late-fused position leaves on a vehicle in
constant-velocity flight (the estimate trails the truth by ``v τ``), the waiting time for the next 8-ms filter
step, the innovation variance ``S = H P Hᵀ + R`` of a direct position observation with
``R = max(σ_param², σ_reported²)`` per NED axis, and the horizon as the largest delay of the sources a vehicle
carries.
"""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from uavgnc.core import frames
from uavgnc.core.messages import Imu, Odometry
from uavgnc.core.rotations import euler_to_quat, quat_to_rotmat
from uavgnc.fcu.estimator.ekf2 import Ekf2
from uavgnc.fcu.estimator.ekf2_inputs import ev_variance, vision_sample
from uavgnc.fcu.estimator.ekf2_params import Ekf2Params, EvNoiseMode, MagMode
from uavgnc.harness.estimation import ekf2_params_for
from uavgnc.sim.sensors.suite import vehicle_sensor_config

G = 9.80665
V_ENU = np.array([1.0, 0.5, 0.0])  # constant velocity of the lag flight [m/s]
P0_ENU = np.array([0.0, 0.0, 1.0])
YAW = 0.3
IMU_PERIOD_US = 4000
EV_HZ = 30
# Only the IMU and vision: no range finder or flow to widen the horizon, GPS delay 0 (issue 15's case).
VISION_ONLY = {"gps_delay_ms": 0.0, "use_baro": False, "use_range": False, "use_flow": False,
               "mag_mode": MagMode.NONE}


def _straight_flight(duration_s: float, latency_us: int, stamp_at_arrival: bool) -> list:
    """IMU at 250 Hz and noise-free vision at 30 Hz of a level vehicle flying ``V_ENU``; vision arrives
    ``latency_us`` after capture and is stamped at capture (or at arrival). Messages in arrival order (an
    IMU sample before a vision message of the same time)."""
    q = euler_to_quat(0.0, 0.0, YAW)
    R = quat_to_rotmat(q)
    f_flu = R.T @ np.array([0.0, 0.0, G])  # no acceleration: the specific force is gravity's reaction
    out: list[tuple[int, int, object]] = []
    for k in range(1, int(duration_s * 1e6 / IMU_PERIOD_US) + 1):
        t = k * IMU_PERIOD_US
        out.append((t, 0, Imu(t, angular_velocity=np.zeros(3), linear_acceleration=f_flu)))
    for k in range(1, int(duration_s * EV_HZ) + 1):
        t = round(k * 1e6 / EV_HZ)
        stamp = t + latency_us if stamp_at_arrival else t
        out.append((t + latency_us, 1, Odometry(stamp, position=P0_ENU + V_ENU * t * 1e-6, orientation=q,
                                                linear_velocity_body=R.T @ V_ENU, angular_velocity_body=np.zeros(3),
                                                frame_id="odom")))
    out.sort(key=lambda m: (m[0], m[1]))
    return [m for *_, m in out]


def _fusion_lag_ms(params: Ekf2Params, latency_us: int, stamp_at_arrival: bool) -> tuple[float, list[int]]:
    """How far the delayed-horizon position trails the truth, as a time [ms]: ``−(p̂ − p)·v / |v|²``, averaged
    over 6–12 s; and the times of the filter steps (for the expectation)."""
    ekf = Ekf2(params, height_source="ev")
    v_ned = frames.enu_to_ned(V_ENU)
    lags, steps = [], []
    for m in _straight_flight(12.0, latency_us, stamp_at_arrival):
        ekf.handle(m)
        ekf.update(m.t_us)
        t = ekf.t_delayed_us
        if isinstance(m, Imu) and t is not None and (not steps or steps[-1] != t):
            steps.append(t)
            if ekf.initialised and t > 6_000_000:
                error = ekf.core.x[7:10] - frames.enu_to_ned(P0_ENU + V_ENU * t * 1e-6)
                lags.append(-float(error @ v_ned) / float(v_ned @ v_ned))
    assert ekf.innovations["ev_pos"].fused
    return 1e3 * float(np.mean(lags)), steps


def _expected_step_wait_ms(steps: list[int]) -> float:
    """Mean wait of a 30 Hz vision sample for the first filter step after it (at the step of its own time the
    sample has just arrived, after that step's IMU sample): ``period − ((t − t_step) mod period)``."""
    period = steps[-1] - steps[-2]
    phase = steps[-1] % period
    times = [round(k * 1e6 / EV_HZ) for k in range(6 * EV_HZ, 12 * EV_HZ)]
    return 1e-3 * float(np.mean([period - ((t - phase) % period) for t in times]))


def test_vision_arriving_80_ms_late_is_fused_at_its_own_time_with_the_gps_delay_at_zero():
    # GIVEN a vehicle flying 1.1 m/s straight and level, vision only, the GPS delay at 0
    # WHEN vision arrives 80 ms after capture, stamped at arrival, and the filter is told EKF2_EV_DELAY = 80 ms
    px4_lag, steps = _fusion_lag_ms(Ekf2Params(**VISION_ONLY, ev_delay_ms=80.0), 80_000, stamp_at_arrival=True)
    # THEN the horizon is the vision delay (not GPS's 110 ms) and the estimate trails the truth by no more than
    # the wait for the next 8-ms filter step (mean over the 30 Hz phases: 4.67 ms), as with no latency at all
    wait = _expected_step_wait_ms(steps)
    assert wait == pytest.approx(4.667, abs=0.01)
    no_latency, _ = _fusion_lag_ms(Ekf2Params(**VISION_ONLY), 0, stamp_at_arrival=False)
    assert px4_lag < 5.0
    assert px4_lag == pytest.approx(wait, abs=0.5) and px4_lag == pytest.approx(no_latency, abs=0.1)
    # AND the same vision stamped at capture with its arrival latency told (the simulated VO) is fused alike
    captured, _ = _fusion_lag_ms(Ekf2Params(**VISION_ONLY, ev_latency_ms=80.0), 80_000, stamp_at_arrival=False)
    assert captured == pytest.approx(px4_lag, abs=0.1)
    # AND without the latency the horizon does not wait for it: fused a whole latency (plus the step) late
    late, _ = _fusion_lag_ms(Ekf2Params(**VISION_ONLY), 80_000, stamp_at_arrival=False)
    assert late == pytest.approx(80.0 + wait, abs=1.0)


# --- reported noise ---------------------------------------------------------------------------------------

#: pose covariance (ROS order: x, y, z ENU, rotations about x, y, z) and twist covariance (FLU body)
POSE_COV_ENU = np.diag([0.09, 0.04, 0.0004, 1e-4, 1e-4, 0.25])
POSE_COV_ENU[0, 1] = POSE_COV_ENU[1, 0] = 0.01  # a correlation: the variances of the axes do not change
TWIST_COV_FLU = np.diag([1e-4, 0.04, 0.09, 1e-4, 1e-4, 1e-4])
P_NED = np.array([1.0, 2.0, -1.0])  # the position of the reported sample (distinct from the others)


def _hovering_filter(params: Ekf2Params) -> tuple[Ekf2, int]:
    """A filter 3 s into a hover at ``P_NED`` with vision that reports no covariance; returns it and the time."""
    q_enu = euler_to_quat(0.0, 0.0, YAW)
    f_flu = quat_to_rotmat(q_enu).T @ np.array([0.0, 0.0, G])
    ekf = Ekf2(params, height_source="ev")
    t = 0
    for k in range(1, 751):
        t = k * IMU_PERIOD_US
        ekf.handle(Imu(t, angular_velocity=np.zeros(3), linear_acceleration=f_flu))
        if k % 8 == 0:
            ekf.handle(Odometry(t, frames.ned_to_enu(P_NED), q_enu, np.zeros(3), np.zeros(3), frame_id="odom"))
    assert ekf.innovations["ev_pos"].fused
    return ekf, t


def _fuse_one_reported_sample(params: Ekf2Params, pose_cov: np.ndarray | None, twist_cov: np.ndarray | None):
    """Fuse one vision sample carrying ``pose_cov``/``twist_cov``; returns the (P before, R, result) of its
    position, velocity and yaw updates, as ``Ekf2Core.fuse`` saw them."""
    ekf, t = _hovering_filter(params)
    calls: dict[str, tuple] = {}
    fuse = ekf.core.fuse

    def spy(model, z, variance, gate, angular=False, dt=0.008):
        P_prior = ekf.core.P.copy()
        result = fuse(model, z, variance, gate, angular, dt)
        z = np.atleast_1d(np.asarray(z, dtype=float))
        if z.shape == (3,) and np.allclose(z, P_NED):
            calls["pos"] = (P_prior, np.asarray(variance, dtype=float), result)
        elif z.shape == (3,):
            calls["vel"] = (P_prior, np.asarray(variance, dtype=float), result)
        elif angular and len(z) == 1 and z[0] == pytest.approx(math.pi / 2 - YAW):
            calls["yaw"] = (P_prior, np.atleast_1d(np.asarray(variance, dtype=float)), result)
        return result

    ekf.core.fuse = spy
    q_enu = euler_to_quat(0.0, 0.0, YAW)
    ekf.handle(Odometry(t + 1, frames.ned_to_enu(P_NED), q_enu, np.zeros(3), np.zeros(3), frame_id="odom",
                        pose_covariance=pose_cov, twist_covariance=twist_cov))
    for k in range(1, 20):
        ekf.handle(Imu(t + k * IMU_PERIOD_US, angular_velocity=np.zeros(3),
                       linear_acceleration=quat_to_rotmat(q_enu).T @ np.array([0.0, 0.0, G])))
    assert {"pos", "vel", "yaw"} <= set(calls)
    return calls


def test_a_reported_covariance_larger_than_the_parameter_inflates_the_innovation_variance():
    # GIVEN EKF2_EVP/EVV/EVA_NOISE = 0.1 (variance 0.01) and EKF2_EV_NOISE_MD = 0
    params = Ekf2Params(ev_noise_mode=EvNoiseMode.REPORTED, **VISION_ONLY)
    # WHEN a sample reports ENU position variances (0.09, 0.04, 0.0004), yaw 0.25, FLU velocity (1e-4, 0.04, 0.09)
    calls = _fuse_one_reported_sample(params, POSE_COV_ENU, TWIST_COV_FLU)
    # THEN R is max(0.01, reported) per axis in NED (north = ENU y, east = ENU x, down = −up) / FRD
    P_prior, R, result = calls["pos"]
    np.testing.assert_allclose(R, [0.04, 0.09, 0.01], rtol=1e-12)
    np.testing.assert_allclose(calls["vel"][1], [0.01, 0.04, 0.09], rtol=1e-12)
    np.testing.assert_allclose(calls["yaw"][1], [0.25], rtol=1e-12)
    # AND the position innovation variance is S = H P Hᵀ + R with H the position rows: P_pp + R per axis
    expected_S = np.diag(P_prior)[7:10] + np.array([0.04, 0.09, 0.01])
    np.testing.assert_allclose(result.innovation_variance, expected_S, rtol=1e-9)
    assert result.fused


def test_the_parameter_only_mode_ignores_the_report_and_a_missing_or_nan_report_falls_back_to_it():
    # GIVEN EKF2_EV_NOISE_MD = 1: the same reported sample gives R = 0.01 on every axis
    calls = _fuse_one_reported_sample(Ekf2Params(ev_noise_mode=EvNoiseMode.PARAMETER, **VISION_ONLY),
                                      POSE_COV_ENU, TWIST_COV_FLU)
    P_prior, R, result = calls["pos"]
    np.testing.assert_allclose(R, [0.01, 0.01, 0.01])
    np.testing.assert_allclose(result.innovation_variance, np.diag(P_prior)[7:10] + 0.01, rtol=1e-9)
    np.testing.assert_allclose(calls["vel"][1], [0.01] * 3)
    np.testing.assert_allclose(calls["yaw"][1], [0.01])
    # AND in mode 0 a NaN pose covariance and an absent twist covariance fall back to the parameter
    nan_pose = np.full((6, 6), np.nan)
    calls = _fuse_one_reported_sample(Ekf2Params(**VISION_ONLY), nan_pose, None)
    np.testing.assert_allclose(calls["pos"][1], [0.01] * 3)
    np.testing.assert_allclose(calls["vel"][1], [0.01] * 3)
    np.testing.assert_allclose(calls["yaw"][1], [0.01])


def test_every_parameter_has_a_unit_and_its_px4_name():
    for f in dataclasses.fields(Ekf2Params):
        assert "unit" in f.metadata, f.name
        doc = f.metadata["doc"]
        assert "EKF2_" in doc or "no parameter" in doc or "no PX4 parameter" in doc, (f.name, doc)


def test_the_mode_parameter_takes_px4_values_and_refuses_others():
    assert Ekf2Params(ev_noise_mode=1).ev_noise_mode is EvNoiseMode.PARAMETER
    assert Ekf2Params().ev_noise_mode is EvNoiseMode.REPORTED  # PX4's default: 0
    with pytest.raises(ValueError, match=r"Ekf2Params.ev_noise_mode must be 0 \(reported\) or 1"):
        Ekf2Params(ev_noise_mode=2)


def test_reported_variances_are_rotated_to_ned_and_frd():
    # a pose covariance with a full ENU position block: the NED variances are those of (y, x, −z)
    A = np.array([[0.3, 0.1, 0.05], [0.1, 0.2, -0.02], [0.05, -0.02, 0.1]])
    pose = np.zeros((6, 6))
    pose[:3, :3] = A @ A.T
    pose[3:, 3:] = np.diag([0.01, 0.02, 0.03])
    twist = np.zeros((6, 6))
    twist[:3, :3] = np.diag([0.004, 0.005, 0.006])
    m = Odometry(0, np.zeros(3), np.array([1.0, 0, 0, 0]), np.zeros(3), np.zeros(3), frame_id="odom",
                 pose_covariance=pose, twist_covariance=twist)
    ev = vision_sample(m)
    C = A @ A.T
    np.testing.assert_allclose(ev.pos_var_ned, [C[1, 1], C[0, 0], C[2, 2]], rtol=1e-12)
    assert ev.yaw_var == pytest.approx(0.03)
    np.testing.assert_allclose(ev.vel_var_frd, [0.004, 0.005, 0.006])
    # and the variance rule itself: max(noise², report) per axis, the parameter without a finite report
    np.testing.assert_allclose(ev_variance(0.1, np.array([0.04, 0.0, 0.02]), EvNoiseMode.REPORTED, 3),
                               [0.04, 0.01, 0.02])
    np.testing.assert_allclose(ev_variance(0.1, np.array([0.04, np.nan, 0.02]), EvNoiseMode.REPORTED, 3), [0.01] * 3)
    np.testing.assert_allclose(ev_variance(0.1, None, EvNoiseMode.REPORTED, 2), [0.01, 0.01])


# --- the fusion horizon -------------------------------------------------------------------------------------

def test_the_horizon_is_the_largest_delay_of_the_enabled_sources():
    # PX4-ECL defaults with every source enabled: GPS's 110 ms
    assert Ekf2Params().max_delay_us == 110_000
    # GPS disabled: the largest of the others (range finder and flow 5 ms)
    assert Ekf2Params(use_gps=False).max_delay_us == 5_000
    # a disabled source's delay does not count, however large
    assert Ekf2Params(use_gps=False, use_flow=False, flow_delay_ms=300.0).max_delay_us == 5_000
    assert Ekf2Params(use_gps=False, mag_mode=MagMode.NONE, mag_delay_ms=200.0).max_delay_us == 5_000
    assert Ekf2Params(use_gps=False, mag_delay_ms=200.0).max_delay_us == 200_000
    # vision: its delay plus its arrival latency
    assert Ekf2Params(use_gps=False, ev_delay_ms=20.0, ev_latency_ms=50.0).max_delay_us == 70_000
    assert Ekf2Params(use_gps=False, use_ev=False, ev_latency_ms=50.0).max_delay_us == 5_000
    # nothing enabled but the IMU: no horizon
    assert Ekf2Params(use_gps=False, use_baro=False, use_range=False, use_flow=False, use_ev=False,
                      mag_mode=MagMode.NONE).max_delay_us == 0
    # and the filter's IMU buffer spans it: the delayed horizon is that far behind the newest IMU sample
    ekf = Ekf2(Ekf2Params(**VISION_ONLY, ev_latency_ms=50.0), height_source="ev")
    for k in range(1, 201):  # an even count: the last sample completes an 8-ms filter step
        ekf.set_imu(k * IMU_PERIOD_US, np.zeros(3), np.array([0.0, 0.0, -G * 0.004]), 0.004)
    assert (k * IMU_PERIOD_US - ekf.t_delayed_us) == 56_000  # 50 ms on the 8-ms grid: 7 steps


def test_a_disabled_source_is_not_fused_and_a_height_source_must_be_enabled():
    ekf = Ekf2(Ekf2Params(use_gps=False))
    ekf.set_gps(1_000_000, 47.0, 8.0, 400.0, np.zeros(3))
    assert len(ekf._fifo["gps"]) == 0
    with pytest.raises(ValueError, match=r"height_source 'baro' needs Ekf2Params.use_baro=True"):
        Ekf2(Ekf2Params(use_baro=False), height_source="baro")
    with pytest.raises(ValueError, match=r"needs Ekf2Params.use_range=True"):
        Ekf2(Ekf2Params(use_range=False), height_source="ev").set_height_source("range")


class _Rig(SimpleNamespace):
    """What ``ekf2_params_for`` reads of a ``SensorRig``: the suite's sensor configuration and mounts."""


@pytest.mark.parametrize(("vehicle", "horizon_ms", "height"), [
    ("rog1", 50, "ev"),  # VO (50 ms latency) + tower (not an EKF2 input): vision only
    ("rog2", 50, "range"),  # VO 50 ms, altimeter 5 ms
    ("rog3", 50, "range"),  # VO 50 ms, altimeter 5 ms, flow 5 ms
    ("antx", 0, "baro"),  # barometer and magnetometer, both EKF2_*_DELAY = 0
])
def test_a_vehicles_horizon_comes_from_its_own_sensors_and_the_vo_latency(vehicle, horizon_ms, height):
    config = vehicle_sensor_config(vehicle)
    rig = _Rig(suite=SimpleNamespace(config=config, altimeter_mount=np.array([0.0, 0.0, -0.05])))
    params = ekf2_params_for(rig, height)
    assert not params.use_gps  # no simulated vehicle carries GPS
    assert params.ev_latency_ms == pytest.approx(50.0 if config.vo else 0.0)  # VoParams.latency_s = 0.05 s
    assert params.ev_delay_ms == 0.0  # stamped at capture: nothing to move
    assert params.max_delay_us == horizon_ms * 1000
    # the companion forwarding the VO on its 50 Hz step adds up to one step
    if config.vo is not None:
        assert ekf2_params_for(rig, height, vision_extra_latency_s=0.02).max_delay_us == 70_000
    with pytest.raises(ValueError, match="vision_extra_latency_s must be a finite number >= 0"):
        ekf2_params_for(rig, height, vision_extra_latency_s=-0.01)
