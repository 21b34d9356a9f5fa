"""Maximum-likelihood refinement of the error model of eq. 3.45–3.47 (beyond the thesis).

The exact discrete model (``state_space.discrete_model``) is run through a time-varying Kalman filter; the
Gaussian log-likelihood of the innovations ``e_k`` with variances ``S_k``,

    log L(Θ) = −½ Σ_k (log 2π S_k + e_k²/S_k),

is maximised over Θ = [N, K, Q_B, T_B] in log coordinates (positivity for free), started from the Allan fit.
The random-walk state is initialised diffusely (z_K = y_0 with a large variance; the first innovation is not
counted). Uncertainties come from the inverse of a finite-difference Hessian of −log L in log coordinates.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from uavgnc.analysis.state_space import discrete_model, model_coefficients
from uavgnc.core.vo_model import AxisErrorModel

Array = NDArray[np.float64]


@numba.njit(cache=True)
def _neg_loglik(y: Array, ad: Array, qd: Array, rd: float, p0b: float, p0k: float) -> float:
    x0 = 0.0
    x1 = y[0]
    p00, p01, p11 = p0b, 0.0, p0k
    a0, a1 = ad[0, 0], ad[1, 1]
    nll = 0.0
    for i in range(y.shape[0]):
        # update with y_i (C = [1, 1])
        s = p00 + 2.0 * p01 + p11 + rd
        e = y[i] - x0 - x1
        if i > 0:
            nll += 0.5 * (math.log(2.0 * math.pi * s) + e * e / s)
        g0 = (p00 + p01) / s
        g1 = (p01 + p11) / s
        x0 += g0 * e
        x1 += g1 * e
        c0 = p00 + p01
        c1 = p01 + p11
        p00 -= g0 * c0
        p01 -= g0 * c1
        p11 -= g1 * c1
        # predict (A_d diagonal)
        x0 *= a0
        x1 *= a1
        p00 = a0 * a0 * p00 + qd[0, 0]
        p01 = a0 * a1 * p01 + qd[0, 1]
        p11 = a1 * a1 * p11 + qd[1, 1]
    return nll


def negative_log_likelihood(y: ArrayLike, rate_hz: float, params: AxisErrorModel) -> float:
    """−log L of ``y`` sampled at ``rate_hz`` under ``params`` (innovation form)."""
    y = np.ascontiguousarray(y, dtype=float)
    d = discrete_model(params, 1.0 / rate_hz)
    p0b = params.gm_variance
    p0k = 1e4 * max(float(np.var(y)), 1e-30) + 1e4 * d.Rd
    return float(_neg_loglik(y, d.Ad, d.Qd, d.Rd, p0b, p0k))


@dataclass(frozen=True)
class MlFit:
    """ML estimate: ``params``, 1σ ``sigma`` of [N, K, Q_B, T_B], ``nll`` at the optimum, ``start``."""

    params: AxisErrorModel
    sigma: Array
    nll: float
    start: AxisErrorModel
    converged: bool

    @property
    def theta(self) -> Array:
        p = self.params
        return np.array([p.n_m_sqrt_s, p.k_m_per_sqrt_s, p.q_b_m2_per_s, p.t_b_s])

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {**model_coefficients(self.params), "nll": self.nll, "converged": self.converged}
        for name, s in zip(("N", "K", "Q_B", "T_B"), self.sigma, strict=True):
            out[f"sigma_{name}"] = float(s) if math.isfinite(s) else None
        return out


def _params(u: Array) -> AxisErrorModel:
    e = np.exp(u)
    return AxisErrorModel(float(e[0]), float(e[1]), float(e[2]), float(e[3]))


def fit_ml(y: ArrayLike, rate_hz: float, start: AxisErrorModel) -> MlFit:
    """Maximise the innovation likelihood of ``y`` from ``start`` (e.g. the Allan fit).

    Zero coefficients in ``start`` are replaced by 1e-3 of the scale the sample increments give them (the
    search runs in logs); T_B starts at least at the sampling interval.
    """
    y = np.ascontiguousarray(y, dtype=float).reshape(-1)
    if y.size < 10:
        raise ValueError(f"too few samples ({y.size}) for a likelihood fit")
    # zero coefficients (dropped by the Allan fit) restart at 1e-3 of the scale the increments give them
    dt = 1.0 / rate_hz
    sd = max(float(np.std(np.diff(y))), 1e-30)
    floors = [1e-3 * sd * math.sqrt(dt), 1e-3 * sd / math.sqrt(dt), 1e-6 * sd**2 / dt, dt]
    u0 = np.log(np.maximum([start.n_m_sqrt_s, start.k_m_per_sqrt_s, start.q_b_m2_per_s, start.t_b_s], floors))
    scale = float(y.size)

    def f(u: Array) -> float:
        if np.any(np.abs(u - u0) > 40):
            return 1e300
        return negative_log_likelihood(y, rate_hz, _params(u)) / scale

    res = minimize(f, u0, method="BFGS", options={"gtol": 1e-7, "eps": 1e-6})
    if not res.success or res.fun > f(u0):  # fall back on the derivative-free search
        nm = minimize(f, u0, method="Nelder-Mead", options={"xatol": 1e-5, "fatol": 1e-10, "maxfev": 4000,
                                                             "adaptive": True})
        res = nm if nm.fun <= res.fun else res
    u = res.x
    h = 1e-3
    H = np.empty((4, 4))
    f0 = f(u)
    for i in range(4):
        for j in range(i, 4):
            ei, ej = np.eye(4)[i] * h, np.eye(4)[j] * h
            H[i, j] = H[j, i] = (f(u + ei + ej) - f(u + ei - ej) - f(u - ei + ej) + f(u - ei - ej)) / (4 * h * h)
    sigma = np.full(4, np.nan)
    try:
        cov_u = np.linalg.inv(H * scale)
        d = np.diag(cov_u)
        if np.all(d > 0):
            sigma = np.sqrt(d) * np.exp(u)
    except np.linalg.LinAlgError:
        pass
    return MlFit(params=_params(u), sigma=sigma, nll=f0 * scale, start=start, converged=bool(res.success))
