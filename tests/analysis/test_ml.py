"""Maximum-likelihood refinement (innovation likelihood) started from the Allan fit: recovery of all four
parameters within 10 % (median) from 1-hour series at 15 Hz.

The test runs 12 seeds (≈ 10 s); ``UAVGNC_FULL_STUDY=1`` runs the 20 seeds of the issue."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
from analysis_helpers import RATE_HZ, TRUTH, simulate

from uavgnc.analysis.allan import allan_variance
from uavgnc.analysis.ml import fit_ml, negative_log_likelihood
from uavgnc.analysis.noise_fit import fit_noise_model
from uavgnc.core.vo_model import AxisErrorModel

THETA = np.array([TRUTH.n_m_sqrt_s, TRUTH.k_m_per_sqrt_s, TRUTH.q_b_m2_per_s, TRUTH.t_b_s])


def test_likelihood_is_highest_near_the_truth():
    y = simulate(TRUTH, 20000, RATE_HZ, np.random.default_rng(0))
    nll0 = negative_log_likelihood(y, RATE_HZ, TRUTH)
    for factor in (0.5, 2.0):
        for field in ("n_m_sqrt_s", "k_m_per_sqrt_s", "q_b_m2_per_s", "t_b_s"):
            p = dataclasses.replace(TRUTH, **{field: getattr(TRUTH, field) * factor})
            assert negative_log_likelihood(y, RATE_HZ, p) > nll0, (field, factor)


def test_ml_recovers_all_four_parameters_from_1_hour_series():
    """GIVEN 1-hour series of known (N, K, Q_B, T_B) WHEN the Allan fit is refined by ML THEN the median
    relative error of each parameter is ≤ 10 % (measured over 20 seeds: N 0.4 %, K 6.1 %, Q_B 2.5 %, T_B 3.8 %;
    90th percentiles 0.6 %, 11 %, 5 %, 9 %)."""
    n_seeds = 20 if os.environ.get("UAVGNC_FULL_STUDY") else 12
    n = int(3600 * RATE_HZ)
    e_allan, e_ml = [], []
    for seed in range(100, 100 + n_seeds):
        y = simulate(TRUTH, n, RATE_HZ, np.random.default_rng(seed))
        fit = fit_noise_model(allan_variance(y, RATE_HZ, np.geomspace(1 / RATE_HZ, n / RATE_HZ / 4, 60)))
        start = AxisErrorModel(fit.n, fit.k, fit.q_b, fit.t_b)
        ml = fit_ml(y, RATE_HZ, start)
        assert ml.nll <= negative_log_likelihood(y, RATE_HZ, start) + 1e-6
        e_allan.append(np.abs(fit.theta / THETA - 1))
        e_ml.append(np.abs(ml.theta / THETA - 1))
    med_allan, med_ml = np.median(e_allan, axis=0), np.median(e_ml, axis=0)
    if os.environ.get("UAVGNC_FULL_STUDY"):
        print("Allan 1 h median", med_allan, "ML median", med_ml, "ML 90th pct", np.percentile(e_ml, 90, axis=0))
    assert np.all(med_ml <= 0.10), med_ml


def test_ml_uncertainties_and_dict():
    y = simulate(TRUTH, 20000, RATE_HZ, np.random.default_rng(1))
    ml = fit_ml(y, RATE_HZ, TRUTH)
    assert np.all(np.isfinite(ml.sigma)) and np.all(ml.sigma > 0)
    assert set(ml.to_dict()) >= {"N", "K", "Q_B", "T_B", "sigma_K", "nll"}
    with pytest.raises(ValueError, match="too few"):
        fit_ml(y[:5], RATE_HZ, TRUTH)
