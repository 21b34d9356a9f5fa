"""The particle-set arithmetic of AMCL (``nav.amcl``): angle wrapping, Fox's KLD sample-size bound, low-variance
resampling, weighted pose moments, the records AMCL publishes (``PoseEstimate2D``, ``ScanMoments``), and the
information one scan brought (``scan_information``, used by ``nav.hybrid_localization``)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.rotations import wrap_angle
from uavgnc.nav.gating import all_finite

Array = NDArray[np.float64]


def wrap(a: ArrayLike) -> Array:
    """Angles wrapped into ``[-π, π)`` [rad]."""
    return (np.asarray(a, dtype=float) + math.pi) % (2.0 * math.pi) - math.pi


def kld_sample_size(k: ArrayLike, err: float, z: float) -> Array:
    """Fox (2003) bound on the number of samples for ``k`` occupied bins (``inf`` for ``k ≤ 1``)."""
    kk = np.asarray(k, dtype=float)
    out = np.full(kk.shape, np.inf)
    m = kk > 1.0
    a = 2.0 / (9.0 * (kk[m] - 1.0))
    out[m] = np.ceil((kk[m] - 1.0) / (2.0 * err) * (1.0 - a + np.sqrt(a) * z) ** 3)
    return out


def systematic_resample(weights: Array, n: int, rng: np.random.Generator) -> NDArray[np.int64]:
    """Low-variance resampling (PR Table 4.4): ``n`` indices for normalised ``weights``."""
    c = np.cumsum(weights)
    c[-1] = 1.0
    u = (rng.random() + np.arange(n)) / n
    return np.minimum(np.searchsorted(c, u, side="right"), len(weights) - 1).astype(np.int64)


@dataclass(frozen=True, eq=False)
class PoseEstimate2D:
    """AMCL output (geometry_msgs/PoseWithCovarianceStamped in ``map``, planar): ``(x, y, yaw)`` [m, rad],
    3 × 3 ``covariance`` over (x, y, yaw), the weight share of the chosen cluster, the number of clusters and of
    particles, and ``odom_pose`` the odometry pose ``(x, y, yaw)`` the estimate belongs to."""

    t_us: int
    x: float
    y: float
    yaw: float
    covariance: Array
    cluster_weight: float
    n_clusters: int
    n_particles: int
    odom_pose: Array

    @property
    def xy(self) -> Array:
        return np.array([self.x, self.y])

    @property
    def sigma_xy_m(self) -> float:
        """sqrt of the largest eigenvalue of the xy covariance [m]."""
        return math.sqrt(max(0.0, float(np.linalg.eigvalsh(self.covariance[:2, :2])[-1])))


@dataclass(frozen=True, eq=False)
class ScanMoments:
    """Weighted moments of the particles of one scan update (module docstring, "Scan moments"): ``(x, y, yaw)``
    means [m, rad] and 3 × 3 covariances of the same ``n_particles`` particles with the weights before the
    scan (``prior_*``: after the motion model) and after it (``posterior_*``); ``ess_*`` the effective sample
    sizes ``1 / Σ w²`` of the two weightings; ``odom_pose`` the odometry pose ``(x, y, yaw)`` of both."""

    t_us: int
    prior_mean: Array
    prior_covariance: Array
    posterior_mean: Array
    posterior_covariance: Array
    n_particles: int
    ess_prior: float
    ess_posterior: float
    odom_pose: Array


def weighted_moments(q: Array, w: Array) -> tuple[Array, Array]:
    """Mean (circular for the yaw) and covariance of the poses ``q`` (n, 3) with weights ``w`` summing to 1."""
    yaw = math.atan2(float(w @ np.sin(q[:, 2])), float(w @ np.cos(q[:, 2])))
    mean = np.array([float(w @ q[:, 0]), float(w @ q[:, 1]), yaw])
    dev = q - mean
    dev[:, 2] = wrap(dev[:, 2])
    cov = (dev * w[:, None]).T @ dev
    return mean, 0.5 * (cov + cov.T)


_MIN_VARIANCE = 1e-12  # a particle covariance eigenvalue [m², rad²] below this: the set has collapsed


def _chi2_ratio_quantile(dof: float, alpha: float) -> float:
    """The ``alpha`` quantile of ``χ²(dof) / dof`` (cached: the ESS takes few distinct values at 1/16 steps)."""
    return _chi2_ratio_cached(round(dof * 16.0) / 16.0, alpha)


@lru_cache(maxsize=4096)
def _chi2_ratio_cached(dof: float, alpha: float) -> float:
    from scipy.stats import chi2  # 0.5 s to import: only once AMCL resamples (issue 13, start-up)

    return float(chi2.ppf(alpha, dof)) / dof


def scan_information(moments: ScanMoments, alpha: float) -> tuple[Array, Array, Array, float] | None:
    """The information one AMCL scan brought (information increment, ``nav.hybrid_localization``): ``(H, z,
    R, var_yaw)``, a pseudo-measurement ``z = H s + v``, ``v ~ N(0, R)``, of ``s = (b_x, b_y, δψ)`` — ``b`` the
    map position less the odometry's, ``δψ`` the yaw less AMCL's prior yaw (prior variance ``var_yaw``) — on the
    k = 1…3 directions (rows of ``H``) where the scan shrank the particle spread by more than the sampling noise
    (the ``alpha`` quantile); None if it brought none (or the moments are degenerate)."""
    Sa = 0.5 * (moments.prior_covariance + moments.prior_covariance.T)
    Sb = 0.5 * (moments.posterior_covariance + moments.posterior_covariance.T)
    ess = moments.ess_posterior
    if not (all_finite(Sa, Sb, moments.prior_mean, moments.posterior_mean, moments.odom_pose) and ess >= 2.0):
        return None
    if min(float(np.linalg.eigvalsh(Sa)[0]), float(np.linalg.eigvalsh(Sb)[0])) <= _MIN_VARIANCE:
        return None  # a collapsed particle set: its covariance is no information
    Sb = Sb * ess / (ess - 1.0)  # unbiased weighted covariance (reliability weights)
    # Whitened by the prior (Σ_prior = L L^T): L⁻¹ Σ_post L⁻ᵀ = V diag(r) V^T, so with T = L⁻ᵀ V,
    # Λ = Σ_post⁻¹ − Σ_prior⁻¹ = T diag(1/r − 1) T^T: T_i^T x is measured with variance r_i / (1 − r_i).
    # In 3-D: the xy marginals would turn the prior's x–y–ψ correlations into information about x.
    Li = np.linalg.inv(np.linalg.cholesky(Sa))
    M = Li @ Sb @ Li.T
    r, V = np.linalg.eigh(0.5 * (M + M.T))
    # Without information (ESS − 1) r ~ χ²(ESS − 1) (a weighted subsample of the prior): keeping the draws below
    # 1 would make information out of the sampling noise, so a direction counts only where r is below the
    # alpha quantile.
    keep = r < _chi2_ratio_quantile(ess - 1.0, alpha)
    if not np.any(keep):
        return None
    rk = r[keep]
    H = (Li.T @ V[:, keep]).T  # rows T_i^T
    d = moments.posterior_mean - moments.prior_mean
    d[2] = wrap_angle(float(d[2]))
    # T_i^T z_eq, z_eq = Λ⁻¹ (Σ_post⁻¹ μ_post − Σ_prior⁻¹ μ_prior) = μ_prior + (T_i^T Δμ) / (1 − r_i); as a
    # measurement of s: the pose is (b + p_OB, ψ_prior + δψ).
    s0 = np.array([moments.prior_mean[0] - moments.odom_pose[0], moments.prior_mean[1] - moments.odom_pose[1], 0.0])
    z = H @ s0 + (H @ d) / (1.0 - rk)
    return H, z, np.diag(rk / (1.0 - rk)), float(Sa[2, 2])
