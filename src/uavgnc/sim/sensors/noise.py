"""Discrete-time noise processes with exact discretisation, and their Allan variances (thesis §3.3, §3.5.2).

Continuous models (one scalar per axis, driven by white noise of PSD ``q``):

* white noise of PSD ``N²`` ("ARW", eq. 3.5–3.6): sampled every ``T_s`` it has variance ``N²/T_s``
  (eq. 3.28);
* random walk ``ż = ω``, PSD of ω = ``K²`` ("RRW", eq. 3.7–3.10; the IMU bias random walk): increment
  variance ``K² T_s``;
* first-order Gauss–Markov ``ż = −z/T_B + ω``, PSD of ω = ``Q_B`` (eq. 3.15–3.18): exact step
  ``z ← e^{−T_s/T_B} z + w``, ``var(w) = Q_B T_B/2 (1 − e^{−2T_s/T_B})`` (eq. 3.26–3.27 in closed form),
  stationary variance ``Q_B T_B/2``.

``VoErrorProcess`` steps the VO position-error model of eq. 3.45–3.47 (GM + RRW states, ARW on the output;
its parameters are ``core.vo_model``'s), per axis, exactly. ``van_loan`` evaluates eq. 3.26–3.27 for any
(A, G Q Gᵀ) and is used to check the closed forms. Each process has an online ``step`` and a vectorised
``sample_path``; with the same generator state both give the same numbers (the normals are drawn in the same
order).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.noise_models import avar_gauss_markov, avar_random_walk, avar_white, gauss_markov_discrete, van_loan
from uavgnc.core.params import check_positive
from uavgnc.core.vo_model import AxisErrorModel

Array = NDArray[np.float64]

__all__ = ["GaussMarkov", "RandomWalk", "VoErrorProcess", "avar_gauss_markov", "avar_random_walk",
           "avar_sampled_gauss_markov", "avar_sampled_random_walk", "avar_white", "gauss_markov_discrete",
           "random_walk_sigma", "van_loan", "vo_avar_sampled", "white_noise_sigma"]


# --- discretisation (gauss_markov_discrete, van_loan: uavgnc.core.noise_models) --------------------------
def white_noise_sigma(psd: float, dt: float) -> float:
    """Standard deviation of sampled white noise of PSD ``psd`` [u²·s] at interval ``dt`` [s] (eq. 3.28)."""
    return math.sqrt(psd / dt)


def random_walk_sigma(psd: float, dt: float) -> float:
    """Standard deviation of one random-walk increment over ``dt`` [s] for driving PSD ``psd`` (eq. 3.9)."""
    return math.sqrt(psd * dt)


# --- Allan variances (the models the simulation must reproduce; eq. 3.5, 3.8, 3.19 in core.noise_models) --
def avar_sampled_random_walk(m: ArrayLike, k: float, tau0: float) -> Array:
    """Exact AVAR of a random walk *sampled* every ``tau0`` with clusters of ``m`` samples:
    ``k² τ0 (2m² + 1)/(6m)``; tends to eq. 3.8 for large ``m`` (at m = 3 it is 5.6 % larger)."""
    m = np.asarray(m, dtype=float)
    return k**2 * tau0 * (2.0 * m**2 + 1.0) / (6.0 * m)


def avar_sampled_gauss_markov(m: ArrayLike, q_b: float, t_b: float, tau0: float) -> Array:
    """Exact AVAR of the GM process sampled every ``tau0`` (AR(1), autocovariance ``σ² φ^j``), clusters of
    ``m`` samples: ``½ var(ȳ₂ − ȳ₁)`` with the cluster-mean covariances summed in closed form."""
    phi, _ = gauss_markov_discrete(q_b, t_b, tau0)
    var = 0.5 * q_b * t_b
    out = []
    for mi in np.atleast_1d(np.asarray(m, dtype=int)):
        j = np.arange(1, 2 * mi)
        c = var * phi**j
        within = mi * var + 2.0 * np.sum((mi - j[: mi - 1]) * c[: mi - 1])
        cross = np.sum(np.minimum(j, 2 * mi - j) * c)
        out.append((within - cross) / mi**2)
    return np.asarray(out)


# --- processes ----------------------------------------------------------------------------------------
class RandomWalk:
    """Random walk of ``n_axes`` independent axes, driving density ``density`` [u/√s] (eq. 3.9)."""

    def __init__(self, density: ArrayLike, initial: ArrayLike | None = None) -> None:
        self.density = np.asarray(density, dtype=float).reshape(-1)
        self.value = np.zeros_like(self.density) if initial is None else np.array(initial, dtype=float).reshape(-1)

    def step(self, dt: float, rng: np.random.Generator, scale: ArrayLike = 1.0) -> Array:
        """Advance by ``dt`` [s] (density multiplied by ``scale``) and return the new value."""
        self.value = self.value + self.density * np.asarray(scale) * math.sqrt(dt) * rng.standard_normal(
            self.density.shape)
        return self.value.copy()

    def sample_path(self, n_steps: int, dt: float, rng: np.random.Generator) -> Array:
        """``(n_steps, n_axes)`` values after each of ``n_steps`` steps of ``dt``; the state ends at the last."""
        w = rng.standard_normal((n_steps, *self.density.shape))
        path = self.value + np.cumsum(w * (self.density * math.sqrt(dt)), axis=0)
        self.value = path[-1].copy()
        return path


class GaussMarkov:
    """First-order Gauss–Markov process per axis (eq. 3.15–3.18), exact discretisation.

    Args:
        psd: driving-noise PSD ``Q_B`` [u²/s] per axis.
        t_corr_s: correlation time ``T_B`` [s].
        rng: if given, the initial state is drawn from the stationary law ``N(0, Q_B T_B/2)``; else 0.
    """

    def __init__(self, psd: ArrayLike, t_corr_s: float, rng: np.random.Generator | None = None) -> None:
        self.psd = np.asarray(psd, dtype=float).reshape(-1)
        self.t_corr_s = float(t_corr_s)
        check_positive("GaussMarkov", t_corr_s=self.t_corr_s)
        std0 = np.sqrt(0.5 * self.psd * self.t_corr_s)
        self.value = np.zeros_like(self.psd) if rng is None else std0 * rng.standard_normal(self.psd.shape)

    def step(self, dt: float, rng: np.random.Generator, scale: ArrayLike = 1.0) -> Array:
        phi, var = gauss_markov_discrete(1.0, self.t_corr_s, dt)
        self.value = phi * self.value + np.sqrt(var * self.psd) * np.asarray(scale) * rng.standard_normal(
            self.psd.shape)
        return self.value.copy()

    def sample_path(self, n_steps: int, dt: float, rng: np.random.Generator) -> Array:
        phi, var = gauss_markov_discrete(1.0, self.t_corr_s, dt)
        w = rng.standard_normal((n_steps, *self.psd.shape)) * np.sqrt(var * self.psd)
        from scipy.signal import lfilter  # here, not at the top: scipy.signal costs 1.3 s of start-up (issue 13)

        path = lfilter([1.0], [1.0, -phi], w, axis=0, zi=(phi * self.value)[None, :])[0]
        self.value = path[-1].copy()
        return path


# --- VO error model (eq. 3.45–3.47; its parameters: core.vo_model) ---------------------------------------
def vo_avar_sampled(axis: AxisErrorModel, m: ArrayLike, tau0: float) -> Array:
    """Exact AVAR of one axis of the model sampled every ``tau0`` [s], clusters of ``m`` samples [m²]."""
    m = np.asarray(m)
    return (avar_white(m * tau0, axis.n_m_sqrt_s) + avar_sampled_random_walk(m, axis.k_m_per_sqrt_s, tau0)
            + avar_sampled_gauss_markov(m, axis.q_b_m2_per_s, axis.t_b_s, tau0))


class VoErrorProcess:
    """The eq. 3.45–3.47 error of independent axes (``core.vo_model.AxisErrorModel`` each), stepped exactly,
    with its covariance.

    ``step(dt, rng, scale_n, scale_k, scale_b)`` multiplies the densities N, K and √Q_B by the given factors
    (speed/altitude effects, degradation zones). Each step draws ``(3, n_axes)`` normals ordered (GM, RRW,
    white). The initial GM state is drawn from its stationary law, the RRW state starts at 0.
    """

    def __init__(self, axes: Sequence[AxisErrorModel], rng: np.random.Generator) -> None:
        self.axes = tuple(axes)
        self.n_axes = len(self.axes)
        self._q_b = [a.q_b_m2_per_s for a in self.axes]
        self._t_b = [a.t_b_s for a in self.axes]
        self._k2 = np.array([a.k2 for a in self.axes])
        self._n2 = np.array([a.n2 for a in self.axes])
        self.var_b = np.array([0.5 * q * t for q, t in zip(self._q_b, self._t_b, strict=True)])  # P of z_B
        self.var_k = np.zeros(self.n_axes)  # P of z_K
        self.z_b = np.sqrt(self.var_b) * rng.standard_normal(self.n_axes)
        self.z_k = np.zeros(self.n_axes)
        self.last_output_var = np.zeros(self.n_axes)
        self._dt = math.nan
        self._phi = self._var_w = np.zeros(self.n_axes)

    def _gm(self, dt: float) -> tuple[Array, Array]:
        """``(φ, var_w)`` per axis for a step of ``dt`` (cached: the VO steps at a constant rate)."""
        if dt != self._dt:
            pairs = [gauss_markov_discrete(q, t, dt) for q, t in zip(self._q_b, self._t_b, strict=True)]
            self._phi = np.array([p[0] for p in pairs])
            self._var_w = np.array([p[1] for p in pairs])
            self._dt = dt
        return self._phi, self._var_w

    def step(self, dt: float, rng: np.random.Generator, scale_n: float = 1.0, scale_k: float = 1.0,
             scale_b: float = 1.0) -> Array:
        """Advance the states by ``dt`` [s] and return the output error z = z_B + z_K + ω_N [m] (eq. 3.46)."""
        phi, var_b = self._gm(dt)
        var_b = var_b * scale_b**2
        var_k = self._k2 * dt * scale_k**2
        var_n = self._n2 / dt * scale_n**2
        w = rng.standard_normal((3, self.n_axes))
        self.z_b = phi * self.z_b + np.sqrt(var_b) * w[0]
        self.z_k = self.z_k + np.sqrt(var_k) * w[1]
        self.var_b = phi**2 * self.var_b + var_b
        self.var_k = self.var_k + var_k
        self.last_output_var = self.var_b + self.var_k + var_n
        return self.z_b + self.z_k + np.sqrt(var_n) * w[2]

    @property
    def slow_error(self) -> Array:
        """z_B + z_K [m]: the part of the error that is a drift of the odom frame (no white noise)."""
        return self.z_b + self.z_k

    def sample_path(self, n_steps: int, dt: float, rng: np.random.Generator) -> Array:
        """``(n_steps, n_axes)`` outputs of ``n_steps`` unit-scale steps of ``dt`` (same numbers as ``step``)."""
        phi, var_b = self._gm(dt)
        w = rng.standard_normal((n_steps, 3, self.n_axes))
        from scipy.signal import lfilter  # as in GaussMarkov.sample_path

        drive = np.sqrt(var_b) * w[:, 0]
        zb = np.empty_like(drive)
        for j in range(self.n_axes):  # one AR(1) filter per axis (its own φ)
            zb[:, j] = lfilter([1.0], [1.0, -phi[j]], drive[:, j], zi=[phi[j] * self.z_b[j]])[0]
        zk = self.z_k + np.cumsum(np.sqrt(self._k2 * dt) * w[:, 1], axis=0)
        self.z_b, self.z_k = zb[-1].copy(), zk[-1].copy()
        self.var_b = phi ** (2 * n_steps) * self.var_b + var_b * (1 - phi ** (2 * n_steps)) / (1 - phi**2)
        self.var_k = self.var_k + self._k2 * dt * n_steps
        self.last_output_var = self.var_b + self.var_k + self._n2 / dt
        return zb + zk + np.sqrt(self._n2 / dt) * w[:, 2]
