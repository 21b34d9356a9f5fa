"""The referee's position NEES (issue 15): a hand case, and a χ²₃ mean of 3 for errors drawn from the reported
covariance (drawn here with numpy, independently of the filter code)."""

import numpy as np
import pytest

from uavgnc.harness.localization_run import position_nees_mean


def test_a_hand_case_and_the_start_time():
    t = np.array([0.0, 10.0])
    truth = np.zeros((2, 3))
    est = [(1_000_000, np.array([1.0, 0.0, 0.0]), np.diag([4.0, 1.0, 1.0])),   # 1²/4 = 0.25
           (2_000_000, np.array([0.0, 2.0, 1.0]), np.diag([1.0, 1.0, 0.25]))]  # 4 + 4 = 8
    assert position_nees_mean(est, t, truth, 0.0) == pytest.approx((0.25 + 8.0) / 2)
    assert position_nees_mean(est, t, truth, 1.5) == pytest.approx(8.0)
    assert np.isnan(position_nees_mean([], t, truth, 0.0))


def test_consistent_errors_have_a_mean_nees_of_three():
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 100.0, 1001)
    truth = np.column_stack([np.sin(t), np.cos(t), 0.01 * t])  # the estimates fall between trace samples
    a = rng.standard_normal((3, 3))
    P = a @ a.T + 0.1 * np.eye(3)
    L = np.linalg.cholesky(P)
    ts = rng.uniform(0.0, 100.0, 4000)
    est = [(round(s * 1e6), np.array([np.sin(s), np.cos(s), 0.01 * s]) + L @ rng.standard_normal(3), P) for s in ts]
    # interpolation between 0.1 s trace samples adds ~(0.1)²/8 m of error; small against P's 0.1 m² floor
    assert position_nees_mean(est, t, truth, 0.0) == pytest.approx(3.0, abs=0.15)
