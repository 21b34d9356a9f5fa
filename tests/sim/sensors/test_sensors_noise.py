"""Noise processes: exact discretisation (closed form = Van Loan, eq. 3.26–3.27), stationary laws, AVAR models
(eq. 3.5, 3.8, 3.19, 3.33) and step/sample_path equivalence."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavgnc.core.vo_model import AxisErrorModel
from uavgnc.sim.sensors.imu import ImuNoise, ImuParams
from uavgnc.sim.sensors.noise import (
    GaussMarkov,
    RandomWalk,
    VoErrorProcess,
    avar_gauss_markov,
    avar_sampled_gauss_markov,
    avar_sampled_random_walk,
    gauss_markov_discrete,
    van_loan,
)


@pytest.mark.parametrize("dt", [1 / 200, 1 / 30, 0.5, 30.0])
def test_vo_closed_form_discretisation_equals_van_loan(dt):
    p = AxisErrorModel()
    A, G, _, Q, _ = p.continuous()
    Ad, Qd, Rd = p.discrete(dt)
    Ad_vl, Qd_vl = van_loan(A, G @ Q @ G.T, dt)
    np.testing.assert_allclose(Ad, Ad_vl, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(Qd, Qd_vl, rtol=1e-9, atol=1e-18)
    assert Rd == pytest.approx(p.n2 / dt)


def test_state_space_is_eq_3_45_to_3_47():
    A, G, C, Q, R = AxisErrorModel().continuous()
    np.testing.assert_array_equal(A, [[-1 / 25.06, 0.0], [0.0, 0.0]])
    np.testing.assert_array_equal(G, np.eye(2))
    np.testing.assert_array_equal(C, [[1.0, 1.0]])
    np.testing.assert_allclose(Q, np.diag([1.27e-6, 8.59e-5]), rtol=1e-12)  # K, N are stored: K², N² to rounding
    assert pytest.approx(4.26e-8, rel=1e-12) == R


def test_gauss_markov_is_stationary_with_variance_q_t_over_2():
    rng = np.random.default_rng(3)
    gm = GaussMarkov(np.full(2000, 2.0), 5.0, rng)
    for _ in range(200):
        gm.step(0.1, rng)
    assert np.var(gm.value) == pytest.approx(0.5 * 2.0 * 5.0, rel=0.08)
    phi, var = gauss_markov_discrete(2.0, 5.0, 0.1)
    assert phi == pytest.approx(math.exp(-0.02))
    assert var == pytest.approx(5.0 * (1 - phi**2))


def test_gm_adev_asymptotes_of_eq_3_19():
    q, t = 1.27e-6, 25.06
    assert avar_gauss_markov(1e-3, q, t) == pytest.approx(q * 1e-3 / 3, rel=1e-3)
    assert avar_gauss_markov(1e5, q, t) == pytest.approx(t**2 * q / 1e5, rel=1e-3)
    assert math.sqrt(avar_gauss_markov(1.89 * t, q, t)) == pytest.approx(0.4365 * math.sqrt(q * t), rel=0.01)


def test_sampled_avar_tends_to_the_continuous_model():
    k, q, t = 0.01, 1e-6, 25.0
    assert avar_sampled_random_walk(3, k, 1.0) / (k**2 * 3 / 3) == pytest.approx(19 / 18)
    assert avar_sampled_random_walk(3000, k, 0.01) == pytest.approx(k**2 * 30 / 3, rel=1e-6)
    assert avar_sampled_gauss_markov(1000, q, t, 0.01)[0] == pytest.approx(avar_gauss_markov(10.0, q, t), rel=1e-3)


def test_step_and_sample_path_give_the_same_numbers():
    p = [AxisErrorModel(), AxisErrorModel(t_b_s=5.0), AxisErrorModel(k_m_per_sqrt_s=0.02)]  # axes differ
    a, b = np.random.default_rng(11), np.random.default_rng(11)
    m1, m2 = VoErrorProcess(p, a), VoErrorProcess(p, b)
    stepped = np.array([m1.step(1 / 30, a) for _ in range(500)])
    np.testing.assert_allclose(m2.sample_path(500, 1 / 30, b), stepped, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(m1.var_b, m2.var_b, rtol=1e-10)
    np.testing.assert_allclose(m1.var_k, m2.var_k, rtol=1e-10)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    n1, n2 = ImuNoise(ImuParams(), a), ImuNoise(ImuParams(), b)
    stepped = np.array([n1.step(0.005, a) for _ in range(300)])
    np.testing.assert_allclose(n2.sample_path(300, 0.005, b), stepped, rtol=1e-10, atol=1e-15)
    for cls, args in ((RandomWalk, ([0.3, 0.1],)), (GaussMarkov, ([0.3, 0.1], 2.0))):
        a, b = np.random.default_rng(1), np.random.default_rng(1)
        g1, g2 = cls(*args), cls(*args)
        stepped = np.array([g1.step(0.01, a) for _ in range(100)])
        np.testing.assert_allclose(g2.sample_path(100, 0.01, b), stepped, rtol=1e-10, atol=1e-15)


def test_vo_model_covariance_matches_the_empirical_spread():
    p, rng = AxisErrorModel(), np.random.default_rng(2)
    model = VoErrorProcess([p] * 4000, rng)
    errors = model.sample_path(300, 1 / 30, rng)  # 10 s
    assert np.var(errors[-1]) == pytest.approx(model.last_output_var[0], rel=0.07)
    expected = 0.5 * p.q_b_m2_per_s * p.t_b_s + p.k2 * 10.0 + p.n2 * 30
    assert model.last_output_var[0] == pytest.approx(expected, rel=1e-3)


def test_bad_parameters_name_the_field():
    with pytest.raises(ValueError, match="t_b_s"):
        AxisErrorModel(t_b_s=0.0)
    with pytest.raises(ValueError, match="k_m_per_sqrt_s"):
        AxisErrorModel(k_m_per_sqrt_s=-1.0)
