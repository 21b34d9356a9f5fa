"""GIVEN the simulated IMU noise and the bare VO error model (no physics) WHEN their overlapping Allan deviation
is computed with allantools over one-hour runs THEN it matches the configured model within 5 % for τ from 0.1 to
100 s (thesis eq. 3.5, 3.8, 3.19, 3.33).

Why an ensemble: at τ = 100 s a one-hour run holds 36 clusters, and the ADEV estimate of a random walk then
scatters by ≈ 12.6 % (1σ, measured over 400 runs). Averaging the AVAR over k independent axis-hours divides that
by √k; the tests average 90 (VO: 30 runs × 3 axes) and 54 (IMU: 18 runs × 3 axes per sensor) axis-hours,
putting the 5 % bound at ≥ 2.9σ.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import allantools
import numpy as np
import pytest
import yaml

from uavgnc.core.vo_model import AxisErrorModel
from uavgnc.sim.sensors.imu import ImuNoise, ImuParams
from uavgnc.sim.sensors.noise import avar_random_walk, avar_white, vo_avar_sampled
from uavgnc.sim.sensors.vo import vo_error_series

HOUR_S = 3600.0
TAUS = np.array([0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0])
REFDATA = Path(os.environ.get("UAVGNC_REFDATA", Path(__file__).resolve().parents[4] / "shared" / "data"))


def _oavar(series: np.ndarray, rate_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """(τ, overlapping AVAR per column) of a (n, k) series by allantools."""
    out = []
    for col in series.T:
        taus, adev, _, _ = allantools.oadev(col, rate=rate_hz, data_type="freq", taus=TAUS)
        out.append(adev**2)
    return taus, np.array(out)


def test_vo_error_adev_matches_eq_3_33_within_5_percent():
    params, rate = AxisErrorModel(), 30.0
    rng = np.random.default_rng(2024)
    avar = []
    for _ in range(30):
        taus, a = _oavar(vo_error_series(params, round(HOUR_S * rate), rate, rng), rate)
        avar.append(a)
    adev = np.sqrt(np.mean(np.concatenate(avar), axis=0))
    model = np.sqrt(params.avar(taus))
    assert taus[0] == pytest.approx(0.1) and taus[-1] == pytest.approx(100.0)
    np.testing.assert_array_less(np.abs(adev / model - 1.0), 0.05)
    # the residual at τ = 0.1 s (≈ +2.4 %) is the point sampling of the random walk (m = 3 samples per cluster):
    exact = np.sqrt(vo_avar_sampled(params, np.round(taus * rate).astype(int), 1 / rate))
    np.testing.assert_array_less(np.abs(adev / exact - 1.0), 0.03)


def test_imu_noise_adev_matches_kalibr_model_within_5_percent():
    params, rate = ImuParams(), ImuParams().rate_hz
    rng = np.random.default_rng(77)
    avar = []
    for _ in range(18):
        noise = ImuNoise(params, rng).sample_path(round(HOUR_S * rate), 1 / rate, rng)
        taus, a = _oavar(noise, rate)
        avar.append(a)
    avar = np.array(avar)  # (runs, 6 channels, taus)
    for sl, n, w in ((slice(0, 3), params.acc_n, params.acc_w), (slice(3, 6), params.gyr_n, params.gyr_w)):
        adev = np.sqrt(avar[:, sl].mean(axis=(0, 1)))
        model = np.sqrt(avar_white(taus, n) + avar_random_walk(taus, w))
        np.testing.assert_array_less(np.abs(adev / model - 1.0), 0.05)


def test_imu_defaults_are_the_euroc_adis16448_values():
    path = REFDATA / "imu" / "euroc_adis16448_kalibr_imu_chain.yaml"
    if not path.exists():
        pytest.skip(f"reference data not found: {path} (set UAVGNC_REFDATA)")
    text = path.read_text().replace("%YAML:1.0", "")
    imu0 = yaml.safe_load(text)["imu0"]
    p = ImuParams()
    assert p.acc_n == imu0["accelerometer_noise_density"]
    assert p.acc_w == imu0["accelerometer_random_walk"]
    assert p.gyr_n == imu0["gyroscope_noise_density"]
    assert p.gyr_w == imu0["gyroscope_random_walk"]
    assert p.rate_hz == imu0["update_rate"]


def test_vo_defaults_are_the_thesis_values():
    p = AxisErrorModel()
    assert (p.k2, p.n2, p.q_b_m2_per_s, p.t_b_s) == pytest.approx((8.59e-5, 4.26e-8, 1.27e-6, 25.06), rel=1e-12)
    assert math.sqrt(p.avar(1.0)) == pytest.approx(math.sqrt(4.26e-8 + 8.59e-5 / 3 + 1.27e-6 / 3), rel=0.01)
