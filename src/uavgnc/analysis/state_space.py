"""State-space error model (eq. 3.45–3.47), discretisation (3.26–3.28), steady-state Kalman predictor
(3.29–3.32) and model PSD against a Welch estimate (Fig. 3.4).

The parameters are ``core.vo_model.AxisErrorModel`` (the one model type of the simulator, the filters and the
fits). Per axis: states (z_B, z_K), ``ż_B = −z_B/T_B + ω_B``, ``ż_K = ω_K``, output ``z = z_B + z_K + ω_N`` with
``Q = diag(Q_B, K²)`` and measurement PSD ``R = N²``. Sampled every T_s: ``A_d = e^{A T_s}`` (``scipy.linalg.expm``),
``Q_d`` by Van Loan (eq. 3.27), ``R_d = N²/T_s`` (eq. 3.28). The predictor gain comes from the DARE solved by
``scipy.linalg.solve_discrete_are``; its one-step innovation ``y_k − ŷ_k`` has variance ``C P Cᵀ + R_d``, which
gives the 3σ bounds.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import expm, solve_discrete_are
from scipy.signal import welch

from uavgnc.core.noise_models import van_loan
from uavgnc.core.params import check_positive
from uavgnc.core.vo_model import AxisErrorModel

Array = NDArray[np.float64]


def discrete_model(p: AxisErrorModel, dt: float) -> DiscreteModel:
    """The model of one axis (``core.vo_model.AxisErrorModel``) sampled every ``dt`` [s]: A_d by ``expm``
    (eq. 3.26), Q_d by Van Loan (eq. 3.27), R_d = N²/T_s (eq. 3.28)."""
    check_positive("discrete_model", dt=dt)
    A, G, C, Q, R = p.continuous()
    Ad = expm(A * dt)
    _, Qd = van_loan(A, G @ Q @ G.T, dt)
    return DiscreteModel(Ad=Ad, Qd=Qd, C=C, Rd=R / dt, dt=dt)


def model_psd(p: AxisErrorModel, f: ArrayLike, one_sided: bool = True) -> Array:
    """Output PSD of one axis at frequencies ``f`` [Hz]: ``Q_B/(T_B⁻² + ω²) + K²/ω² + N²`` (two-sided,
    eq. 3.18, 3.7); one-sided (as ``scipy.signal.welch`` returns) is twice that [u²/Hz]."""
    w = 2.0 * math.pi * np.asarray(f, dtype=float)
    with np.errstate(divide="ignore"):
        s = p.q_b_m2_per_s / (p.t_b_s**-2 + w**2) + p.k2 / w**2 + p.n2
    return 2.0 * s if one_sided else s


def model_coefficients(p: AxisErrorModel) -> dict[str, float]:
    """``{"N", "K", "Q_B", "T_B"}`` of one axis, as the thesis tabulates them (§3.5.3)."""
    return {"N": p.n_m_sqrt_s, "K": p.k_m_per_sqrt_s, "Q_B": p.q_b_m2_per_s, "T_B": p.t_b_s}


@dataclass(frozen=True)
class DiscreteModel:
    """``x_{k+1} = A_d x_k + w_k``, ``y_k = C x_k + v_k``, ``w ~ N(0, Q_d)``, ``v ~ N(0, R_d)`` (eq. 3.24–3.25)."""

    Ad: Array
    Qd: Array
    C: Array
    Rd: float
    dt: float


@dataclass(frozen=True)
class Prediction:
    """One-step-ahead prediction of a validation series (Figs. 3.5–3.6).

    Attributes:
        t: time [s]; y: measured error; y_hat: predicted output ŷ_k (from data up to k − 1);
        sigma: 1σ of the innovation y_k − ŷ_k (steady state, √(C P Cᵀ + R_d)).
    """

    t: Array
    y: Array
    y_hat: Array
    sigma: float

    @property
    def error(self) -> Array:
        return self.y - self.y_hat

    @property
    def coverage_3sigma(self) -> float:
        """Fraction of samples with |y − ŷ| ≤ 3σ."""
        return float(np.mean(np.abs(self.error) <= 3.0 * self.sigma))

    def to_dict(self) -> dict[str, Any]:
        return {"sigma": self.sigma, "coverage_3sigma": self.coverage_3sigma,
                "rms_error": float(np.sqrt(np.mean(self.error**2))), "n": int(self.y.size)}

    def plot(self, axes: Any = None, label: str = "") -> Any:
        """Two panels: data and prediction (Fig. 3.5); error with ±3σ (Fig. 3.6)."""
        import matplotlib.pyplot as plt

        if axes is None:
            _, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
        axes[0].plot(self.t, self.y, lw=0.8, label=f"{label} data".strip())
        axes[0].plot(self.t, self.y_hat, lw=0.8, label=f"{label} prediction".strip())
        axes[0].set_ylabel("error")
        axes[0].legend()
        axes[1].plot(self.t, self.error, lw=0.6, label="y − ŷ")
        axes[1].axhline(3 * self.sigma, color="r", ls="--", label="±3σ")
        axes[1].axhline(-3 * self.sigma, color="r", ls="--")
        axes[1].set_xlabel("t [s]")
        axes[1].legend()
        return axes


@dataclass(frozen=True)
class SteadyStateKalmanPredictor:
    """Steady-state one-step predictor of eq. 3.29–3.32 for a discrete model."""

    model: DiscreteModel
    P: Array = field(init=False)
    K: Array = field(init=False)

    def __post_init__(self) -> None:
        m = self.model
        R = np.atleast_2d(m.Rd)
        P = solve_discrete_are(m.Ad.T, m.C.T, m.Qd, R)  # eq. 3.29 (prior covariance)
        K = m.Ad @ P @ m.C.T @ np.linalg.inv(m.C @ P @ m.C.T + R)  # eq. 3.30
        object.__setattr__(self, "P", P)
        object.__setattr__(self, "K", K)

    @property
    def innovation_sigma(self) -> float:
        """√(C P Cᵀ + R_d): 1σ of y_k − ŷ_k."""
        m = self.model
        return float(math.sqrt((m.C @ self.P @ m.C.T)[0, 0] + m.Rd))

    def predict(self, y: ArrayLike, t: ArrayLike | None = None, x0: ArrayLike | None = None) -> Prediction:
        """ŷ_k for each sample (eq. 3.31–3.32), starting from ``x0`` (default: z_K = y_0, z_B = 0)."""
        m = self.model
        y = np.asarray(y, dtype=float).reshape(-1)
        x = np.array([0.0, y[0]]) if x0 is None else np.asarray(x0, dtype=float).copy()
        F = m.Ad - self.K @ m.C
        k = self.K[:, 0]
        c = m.C[0]
        y_hat = np.empty_like(y)
        f00, f01, f10, f11 = F[0, 0], F[0, 1], F[1, 0], F[1, 1]
        x0_, x1_ = float(x[0]), float(x[1])
        for i in range(y.size):
            y_hat[i] = c[0] * x0_ + c[1] * x1_
            x0_, x1_ = f00 * x0_ + f01 * x1_ + k[0] * y[i], f10 * x0_ + f11 * x1_ + k[1] * y[i]
        tt = np.arange(y.size) * m.dt if t is None else np.asarray(t, dtype=float)
        return Prediction(t=tt, y=y, y_hat=y_hat, sigma=self.innovation_sigma)


@dataclass(frozen=True)
class PsdComparison:
    """Welch estimate (single segment, no averaging) against model PSDs (Fig. 3.4)."""

    f: Array
    welch: Array
    models: dict[str, Array]

    def to_dict(self) -> dict[str, Any]:
        return {"f": self.f.tolist(), "welch": self.welch.tolist(), **{k: v.tolist() for k, v in self.models.items()}}

    def plot(self, ax: Any = None) -> Any:
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots()
        ax.loglog(self.f, self.welch, lw=0.5, color="0.5", label="Welch (no averaging)")
        for name, v in self.models.items():
            ax.loglog(self.f, v, lw=1.5, label=name)
        ax.set_xlabel("f [Hz]")
        ax.set_ylabel("PSD [u²/Hz]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        return ax


def rate_ramp_psd(f: ArrayLike, r: float, one_sided: bool = True) -> Array:
    """PSD of the rate ramp of coefficient ``r`` (eq. 3.20): ``R²/(2πf)³`` (two-sided; one-sided twice that)."""
    w = 2.0 * math.pi * np.asarray(f, dtype=float)
    with np.errstate(divide="ignore"):
        s = r**2 / w**3
    return 2.0 * s if one_sided else s


def psd_comparison(y: ArrayLike, rate_hz: float,
                   models: dict[str, AxisErrorModel | Callable[[Array], Array]]) -> PsdComparison:
    """One-sided PSD of ``y`` by ``scipy.signal.welch`` with one segment the length of the series (no
    averaging, Hann window, mean removed), against each model's one-sided PSD (an ``AxisErrorModel`` or a
    function of the frequency [Hz], e.g. model 2 with ``rate_ramp_psd`` added)."""
    y = np.asarray(y, dtype=float).reshape(-1)
    f, p = welch(y, fs=rate_hz, nperseg=y.size, detrend="constant")
    f, p = f[1:], p[1:]
    return PsdComparison(f=f, welch=p, models={name: (model_psd(m, f) if isinstance(m, AxisErrorModel) else m(f))
                                               for name, m in models.items()})
