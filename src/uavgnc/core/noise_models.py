"""Model Allan variances and exact discretisation of the fundamental noise terms (thesis §3.3.1–3.3.2).

One pure implementation shared by the simulator (``sim.sensors.noise``, which *generates* errors) and the
analysis toolkit (``analysis``, which *estimates* them). All functions take SI values; ``tau`` is the cluster
time [s].

* white noise of PSD ``N²`` (ARW, eq. 3.5): AVAR ``N²/τ``;
* random walk of driving PSD ``K²`` (RRW, eq. 3.8): AVAR ``K² τ/3``;
* first-order Gauss–Markov of driving PSD ``Q_B`` and correlation time ``T_B`` (eq. 3.19 squared);
* rate ramp of coefficient ``R`` (eq. 3.21): AVAR ``R² τ²/2``;
* bias instability of coefficient ``B`` and cut-off ``f_0`` (eq. 3.12, written as the variance it gives);
* ``van_loan``: ``(A_d, Q_d)`` of eq. 3.26–3.27 by Van Loan's matrix exponential.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def avar_white(tau: ArrayLike, n: float) -> Array:
    """AVAR of white noise of density ``n`` [u·√s]: ``n²/τ`` (eq. 3.5)."""
    return n**2 / np.asarray(tau, dtype=float)


def avar_random_walk(tau: ArrayLike, k: float) -> Array:
    """AVAR of a random walk of density ``k`` [u/√s]: ``k² τ/3`` (eq. 3.8)."""
    return k**2 * np.asarray(tau, dtype=float) / 3.0


def avar_gauss_markov(tau: ArrayLike, q_b: float, t_b: float) -> Array:
    """AVAR of the GM process of eq. 3.15 with driving PSD ``q_b`` [u²/s] and correlation time ``t_b`` [s]
    (square of eq. 3.19)."""
    tau = np.asarray(tau, dtype=float)
    x = tau / t_b
    # 3 − 4e^{−x} + e^{−2x} = −4 expm1(−x) + expm1(−2x): no cancellation for τ ≪ T_B
    inner = 1.0 - (-4.0 * np.expm1(-x) + np.expm1(-2.0 * x)) / (2.0 * x)
    return t_b**2 * q_b / tau * inner


def avar_rate_ramp(tau: ArrayLike, r: float) -> Array:
    """AVAR of the rate ramp of coefficient ``r`` [u/s]: ``r² τ²/2`` (eq. 3.21)."""
    tau = np.asarray(tau, dtype=float)
    return 0.5 * r**2 * tau**2


def avar_bias_instability(tau: ArrayLike, b: float, f0: float) -> Array:
    """AVAR of bias instability of coefficient ``b`` and cut-off ``f0`` [Hz] (eq. 3.11–3.13):
    ``(2B²/π)[ln 2 − sin³x (sin x + 4x cos x)/(2x²) + Ci(2x) − Ci(4x)]``, ``x = π f0 τ``; it tends to
    ``(0.664 B)²`` for ``τ ≫ 1/f0`` (eq. 3.14)."""
    from scipy.special import sici  # imported here: the sensors import this module at start-up (issue 13)

    x = math.pi * f0 * np.asarray(tau, dtype=float)
    _, ci2 = sici(2.0 * x)
    _, ci4 = sici(4.0 * x)
    s = np.sin(x)
    return 2.0 * b**2 / math.pi * (math.log(2.0) - s**3 * (s + 4.0 * x * np.cos(x)) / (2.0 * x**2) + ci2 - ci4)


def gauss_markov_discrete(psd: float, t_corr_s: float, dt: float) -> tuple[float, float]:
    """``(φ, var_w)`` of the exact step of eq. 3.15: ``φ = e^{−dt/T_B}``, ``var_w = Q_B T_B/2 (1 − φ²)``."""
    phi = math.exp(-dt / t_corr_s)
    return phi, 0.5 * psd * t_corr_s * -math.expm1(-2.0 * dt / t_corr_s)


def van_loan(A: ArrayLike, GQGt: ArrayLike, dt: float) -> tuple[Array, Array]:
    """``(A_d, Q_d)`` of ``ẋ = A x + G w`` over ``dt`` (eq. 3.26–3.27) by Van Loan's matrix exponential:
    ``expm([[−A, GQGᵀ], [0, Aᵀ]] dt) = [[·, A_d⁻¹ Q_d], [0, A_dᵀ]]``."""
    from scipy.linalg import expm  # imported here: the sensors import this module at start-up (issue 13)

    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = np.asarray(GQGt, dtype=float)
    M[n:, n:] = A.T
    E = expm(M * dt)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    return Ad, 0.5 * (Qd + Qd.T)
