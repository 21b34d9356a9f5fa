"""The particle-set arithmetic of AMCL (``nav.amcl``): angle wrapping, Fox's KLD sample-size bound, low-variance
resampling, weighted pose moments, and the records AMCL publishes (``PoseEstimate2D``, ``ScanMoments``)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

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
