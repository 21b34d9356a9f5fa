"""Why the companion filters model the VO drift as a random walk of matched power (issue 15: "compare both,
keep the better, explain").

A 1-D drift d = z_B + z_K of the §3.5.3 model (K at the LDC tours' ×3 condition factor) is re-anchored by a fix
y = d + v, σ_v = 5 cm, every 5 s, and estimated between fixes by (a) one random-walk state of PSD
``matched_random_walk_psd(5 s)`` and (b) the augmented state (z_B, z_K) with the exact discrete model. The
drift and the fixes are drawn here with numpy, stepping the closed forms written out in this file.

Measured (20 000 s, seeds 15 / 16): RMSE 6.1128 / 5.9729 cm for both to four digits, mean NEES 1.029 / 0.990
for both (1 is consistent for one dof): with the thesis' numbers the GM term is ~100× below K² at every τ, so the
augmented state buys nothing; the random walk keeps the thesis' state (eq. 4.12) and one state per axis instead
of two. It is kept.
"""

import math

import numpy as np
import pytest

from uavgnc.core.vo_model import AxisErrorModel

DT, FIX_EVERY, SIGMA_FIX, T_END = 0.1, 50, 0.05, 20_000.0  # 10 Hz, a fix every 5 s, 4000 fixes


def _drift(axis: AxisErrorModel, n: int, rng: np.random.Generator) -> np.ndarray:
    phi = math.exp(-DT / axis.t_b_s)
    sb = math.sqrt(0.5 * axis.q_b_m2_per_s * axis.t_b_s * (1 - phi * phi))
    zb = np.empty(n)
    z = math.sqrt(0.5 * axis.q_b_m2_per_s * axis.t_b_s) * rng.standard_normal()
    w = rng.standard_normal(n)
    for i in range(n):
        z = phi * z + sb * w[i]
        zb[i] = z
    return zb + np.cumsum(axis.k_m_per_sqrt_s * math.sqrt(DT) * rng.standard_normal(n))


def _random_walk_filter(y, fix, W):
    b, P = 0.0, 1.0
    est, var = np.empty(len(y)), np.empty(len(y))
    for i in range(len(y)):
        P += W * DT
        if fix[i]:
            k = P / (P + SIGMA_FIX**2)
            b, P = b + k * (y[i] - b), (1 - k) * P
        est[i], var[i] = b, P
    return est, var


def _augmented_filter(y, fix, axis):
    phi = math.exp(-DT / axis.t_b_s)
    A = np.diag([phi, 1.0])
    Q = np.diag([0.5 * axis.q_b_m2_per_s * axis.t_b_s * (1 - phi * phi), axis.k2 * DT])
    H = np.array([1.0, 1.0])
    x, P = np.zeros(2), np.diag([0.5 * axis.q_b_m2_per_s * axis.t_b_s, 1.0])
    est, var = np.empty(len(y)), np.empty(len(y))
    for i in range(len(y)):
        x, P = A @ x, A @ P @ A.T + Q
        if fix[i]:
            s = H @ P @ H + SIGMA_FIX**2
            k = P @ H / s
            x, P = x + k * (y[i] - H @ x), P - np.outer(k, H @ P)
        est[i], var[i] = H @ x, H @ P @ H
    return est, var


def test_the_matched_random_walk_is_as_good_as_the_augmented_state():
    base = AxisErrorModel()
    axis = AxisErrorModel(base.n_m_sqrt_s, 3.0 * base.k_m_per_sqrt_s, base.q_b_m2_per_s, base.t_b_s)
    rng = np.random.default_rng(15)
    n = int(T_END / DT)
    d = _drift(axis, n, rng)
    fix = (np.arange(n) % FIX_EVERY) == FIX_EVERY - 1
    y = d + SIGMA_FIX * rng.standard_normal(n)
    results = {}
    for name, (est, var) in {"rw": _random_walk_filter(y, fix, axis.matched_random_walk_psd(FIX_EVERY * DT)),
                             "augmented": _augmented_filter(y, fix, axis)}.items():
        e = (est - d)[1000:]
        results[name] = (math.sqrt(float(np.mean(e**2))), float(np.mean(e**2 / var[1000:])))
    (rms_rw, nees_rw), (rms_aug, nees_aug) = results["rw"], results["augmented"]
    assert rms_rw == pytest.approx(rms_aug, rel=0.01)   # the GM term is tiny against K² (×100 at every τ)
    assert nees_rw == pytest.approx(1.0, abs=0.05) and nees_aug == pytest.approx(1.0, abs=0.05)
