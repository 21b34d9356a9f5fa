"""State-space model (eq. 3.45–3.47), discretisation (3.26–3.28), steady-state Kalman predictor (3.29–3.32),
and the model PSD against a Welch estimate (Fig. 3.4)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from analysis_helpers import RATE_HZ, TRUTH, simulate

from uavgnc.analysis.allan import allan_variance
from uavgnc.analysis.noise_fit import fit_noise_model
from uavgnc.analysis.state_space import SteadyStateKalmanPredictor, discrete_model, model_psd, psd_comparison
from uavgnc.core.vo_model import AxisErrorModel

DT = 1.0 / RATE_HZ


def test_thesis_defaults_are_section_3_5_3():
    p = AxisErrorModel()
    assert p.k2 == pytest.approx(8.59e-5) and p.n2 == pytest.approx(4.26e-8)
    assert p.q_b_m2_per_s == 1.27e-6 and p.t_b_s == 25.06
    with pytest.raises(ValueError, match="t_b"):
        AxisErrorModel(t_b_s=0.0)


def test_discretisation_matches_closed_forms():
    d = discrete_model(TRUTH, DT)
    phi = math.exp(-DT / TRUTH.t_b_s)
    np.testing.assert_allclose(d.Ad, np.diag([phi, 1.0]), rtol=1e-14)
    np.testing.assert_allclose(np.diag(d.Qd), [0.5 * TRUTH.q_b_m2_per_s * TRUTH.t_b_s * (1 - phi**2), TRUTH.k2 * DT],
                               rtol=1e-10)
    assert d.Qd[0, 1] == pytest.approx(0.0, abs=1e-30)
    assert d.Rd == pytest.approx(TRUTH.n2 / DT)  # eq. 3.28
    # small T_s: Q_d ≈ G Q Gᵀ T_s
    np.testing.assert_allclose(np.diag(discrete_model(TRUTH, 1e-5).Qd), np.array([TRUTH.q_b_m2_per_s, TRUTH.k2]) * 1e-5,
                               rtol=1e-5)


def test_dare_solution_satisfies_eq_3_29_and_gain_eq_3_30():
    pred = SteadyStateKalmanPredictor(discrete_model(TRUTH, DT))
    d, P = pred.model, pred.P
    S = d.C @ P @ d.C.T + d.Rd
    residual = d.Ad @ P @ d.Ad.T + d.Qd - d.Ad @ P @ d.C.T @ np.linalg.inv(S) @ d.C @ P @ d.Ad.T - P
    assert np.max(np.abs(residual)) < 1e-12 * np.max(np.abs(P))
    np.testing.assert_allclose(pred.K, d.Ad @ P @ d.C.T @ np.linalg.inv(S))
    assert np.all(np.abs(np.linalg.eigvals(d.Ad - pred.K @ d.C)) < 1)  # stable predictor


def test_predictor_innovations_are_white_with_the_predicted_variance():
    y = simulate(TRUTH, 20000, RATE_HZ, np.random.default_rng(2))
    pr = SteadyStateKalmanPredictor(discrete_model(TRUTH, DT)).predict(y)
    e = pr.error[500:]
    assert e.std() == pytest.approx(pr.sigma, rel=0.03)
    rho1 = np.corrcoef(e[:-1], e[1:])[0, 1]
    assert abs(rho1) < 0.03


def test_predictor_3sigma_coverage_on_a_validation_series_with_the_allan_model():
    """GIVEN a model fitted by Allan variance on a 6-hour series WHEN the predictor runs on an independent
    1-hour validation series THEN 99–100 % of the samples lie inside the 3σ bounds (Gaussian: 99.73 %)."""
    rng = np.random.default_rng(11)
    train = simulate(TRUTH, int(6 * 3600 * RATE_HZ), RATE_HZ, rng)
    fit = fit_noise_model(allan_variance(train, RATE_HZ, np.geomspace(DT, 5000, 60)))
    model = AxisErrorModel(fit.n, fit.k, fit.q_b, fit.t_b)
    val = simulate(TRUTH, int(3600 * RATE_HZ), RATE_HZ, rng)
    pr = SteadyStateKalmanPredictor(discrete_model(model, DT)).predict(val)
    assert 0.99 <= pr.coverage_3sigma <= 1.0
    assert pr.to_dict()["n"] == val.size


def test_model_psd_agrees_with_welch_without_averaging():
    """The one-sided model PSD 2 S(2πf) against a single-segment Welch periodogram of a 2-hour series: the
    band-averaged ratio is 1 within 15 % in every decade from 1e-3 Hz to Nyquist."""
    y = simulate(TRUTH, int(2 * 3600 * RATE_HZ), RATE_HZ, np.random.default_rng(4))
    cmp = psd_comparison(y, RATE_HZ, {"truth": TRUTH})
    ratio = cmp.welch / cmp.models["truth"]
    for lo in (1e-3, 1e-2, 1e-1, 1.0):
        band = (cmp.f >= lo) & (cmp.f < 10 * lo) & (cmp.f < 0.95 * RATE_HZ / 2)
        assert ratio[band].mean() == pytest.approx(1.0, rel=0.15), (lo, ratio[band].mean())
    # white-noise floor: one-sided 2 N²
    assert model_psd(TRUTH, 1e6) == pytest.approx(2 * TRUTH.n2, rel=1e-6)


def test_plots_draw_on_given_axes():
    from matplotlib.figure import Figure

    y = simulate(TRUTH, 3000, RATE_HZ, np.random.default_rng(0))
    pr = SteadyStateKalmanPredictor(discrete_model(TRUTH, DT)).predict(y)
    fig = Figure()
    pr.plot(fig.subplots(2, 1))
    psd_comparison(y, RATE_HZ, {"m": TRUTH}).plot(Figure().add_subplot(1, 1, 1))
    assert len(fig.axes[1].lines) == 3


def test_rate_ramp_psd_and_callable_models():
    from uavgnc.analysis.state_space import rate_ramp_psd

    assert rate_ramp_psd(1 / (2 * math.pi), 3.0, one_sided=False) == pytest.approx(9.0)  # R²/(2πf)³ at 2πf = 1
    y = simulate(TRUTH, 3000, RATE_HZ, np.random.default_rng(0))
    cmp = psd_comparison(y, RATE_HZ, {"m1": TRUTH, "m2": lambda f: model_psd(TRUTH, f) + rate_ramp_psd(f, 1e-6)})
    assert np.all(cmp.models["m2"] > cmp.models["m1"])
