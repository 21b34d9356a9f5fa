"""Adaptive Monte Carlo Localization on the 2-D map of the known arena (thesis §4.4.2, refs. [251, 252]).

The textbook filter (Thrun, Burgard, Fox, *Probabilistic Robotics* 2005 = PR; Fox 2003; as in ROS ``amcl`` /
nav2 ``nav2_amcl``) for the pose ``x = (x, y, ψ)`` of ``base_link`` in ``map``:

* **Motion** from the increments of the odometry pose in ``odom`` (the drifting VO or EKF2 output) since the
  last filter update. ``motion_model = "diff"``: ``sample_motion_model_odometry`` (PR Table 5.6; δrot1, δtrans,
  δrot2 with noise std ``sqrt(α1 δrot² + α2 δtrans²)`` on the rotations and ``sqrt(α3 δtrans² + α4 (δrot1² +
  δrot2²))`` on the translation; nav2's fixes: δrot1 = 0 under 1 cm, the rotation noise uses the smaller of
  δrot and δrot − π so reversing is not a half turn). ``"omni"`` (default): nav2's ``OmniMotionModel`` for
  holonomic bases (translation along the odometry bearing, a strafe noise ``sqrt(α1 δrot² + α5 δtrans²)``);
  a multirotor flies sideways, where the differential model would turn every sideways step into ±90° of
  heading noise.
* **Measurement**: the likelihood field (PR Table 6.3; ``nav.likelihood_field``) of the scan end points
  (``nav.scan``), ``log w_i = γ Σ_j log p(z_j | x_i, m)``, beams without a return skipped. ``γ`` =
  ``likelihood_exponent`` (1 = PR); γ < 1 tempers the product for correlated beams (all stereo beams see the
  same surfaces), which keeps the particle cloud and hence the published covariance from collapsing.
* **Resampling**: KLD-sampling (Fox 2003): the set size is the smallest ``n`` with ``n ≥ (k − 1)/(2ε) ·
  (1 − 2/(9(k − 1)) + sqrt(2/(9(k − 1))) z_{1−δ})³`` where ``k`` is the number of histogram bins (0.5 m ×
  0.5 m × 10°, nav2's) occupied by the first ``n`` of a random-order draw from the weighted set, clamped to
  ``[min_particles, max_particles]``; the new set of that size is then drawn by low-variance (systematic)
  resampling (PR Table 4.4).
* **Recovery** (Augmented MCL, PR Table 8.3): ``w_slow += α_slow (w_avg − w_slow)``, ``w_fast += α_fast (w_avg
  − w_fast)``; each resampled particle is replaced with probability ``max(0, 1 − w_fast / w_slow)`` by a pose
  drawn uniformly over the free space of the map. ``w_avg`` is taken per beam (the ``m``-th root of the mean
  particle likelihood of an ``m``-beam scan, in the log domain) so that scans with different numbers of valid
  beams are comparable and the ratio does not under/overflow.
* **Update thresholds**: the filter updates only after a translation ``update_min_d_m`` or a rotation
  ``update_min_a_rad`` (nav2 ``update_min_d``/``update_min_a``), or when forced (first scan after an
  initialisation).
* **Estimate**: the particles are clustered on the xy histogram (8-connected occupied bins,
  ``scipy.ndimage.label``, like nav2's kd-tree clusters); the estimate is the weighted mean and covariance of
  the heaviest cluster (circular mean of the yaw).
* **Scan moments** (for a fusion of what one scan brought, ``nav.hybrid_localization``): at each scan update
  ``scan_moments`` holds the mean and covariance of the same particles — the estimate's cluster less the poses
  the recovery injected at the last resampling — with their weights just before the scan (after the motion
  model) and just after it (those of the estimate). Both are moments of one particle set, so ``Σ_post⁻¹ −
  Σ_prior⁻¹`` approximates the information of that scan's likelihood alone; a sharp scan leaves few particles
  with weight (``ess_posterior`` ≈ 10 of 500 is common), so the user must allow for their sampling noise.
  Computing the moments draws no random number: the filter runs exactly as without them.

The thesis gives no AMCL values: the defaults are nav2's (``min_particles`` 500, ``max_particles`` 2000,
``pf_err`` 0.05, α1…α5 0.2, ``update_min_d`` 0.25 m, ``update_min_a`` 0.2 rad, ``resample_interval`` 1) with
two exceptions: ``kld_delta`` 0.01 is used as Fox's δ (z = 2.33; nav2's ``pf_z`` = 0.99 is plugged in as the
quantile value itself), and recovery is on with ROS 1 ``amcl``'s suggested α_slow 0.001, α_fast 0.1 (nav2's
default 0 disables it).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import label
from scipy.special import logsumexp

from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.nav.amcl_kernels import particle_log_likelihoods
from uavgnc.nav.likelihood_field import LikelihoodField
from uavgnc.nav.particle_set import (
    PoseEstimate2D,
    ScanMoments,
    kld_sample_size,
    systematic_resample,
    weighted_moments,
    wrap,
)
from uavgnc.nav.scan import Scan2D

log = logging.getLogger(__name__)
Array = NDArray[np.float64]
MOTION_MODELS = ("omni", "diff")


@lru_cache(maxsize=16)
def _standard_normal_quantile(probability: float) -> float:
    """The ``probability`` quantile of N(0, 1) (``z_{1−δ}`` of Fox's KLD bound)."""
    from scipy.stats import norm  # 0.5 s to import: only once an AMCL is built (issue 13, start-up)

    return float(norm.ppf(probability))


@dataclass(frozen=True)
class AmclParams:
    """AMCL parameters (defaults: nav2 / ROS ``amcl``, see the module docstring)."""

    min_particles: int = unit("", 500, "lower bound of the KLD set size (nav2 min_particles)")
    max_particles: int = unit("", 2000, "upper bound of the KLD set size (nav2 max_particles)")
    kld_err: float = unit("", 0.05, "ε: bound on the KL divergence of the sample set (nav2 pf_err)")
    kld_delta: float = unit("", 0.01, "δ: the bound holds with probability 1 − δ (Fox 2003)")
    bin_xy_m: float = unit("m", 0.5, "KLD / cluster histogram bin, x and y")
    bin_yaw_rad: float = unit("rad", math.radians(10.0), "KLD histogram bin, yaw")
    motion_model: str = unit("", "omni", "'omni' (nav2 OmniMotionModel) or 'diff' (PR Table 5.6)")
    # the α keep nav2's names, whose meaning depends on the model (nav2 OmniMotionModel quirk):
    alpha1: float = unit("", 0.2, "diff: rotation noise from rotation; omni: translation and strafe from rotation")
    alpha2: float = unit("", 0.2, "rotation noise from translation (both models)")
    alpha3: float = unit("", 0.2, "translation noise from translation (both models)")
    alpha4: float = unit("", 0.2, "diff: translation noise from rotation; omni: rotation noise from rotation")
    alpha5: float = unit("", 0.2, "strafe noise from translation (omni only)")
    likelihood_exponent: float = unit("", 1.0, "γ: the scan log-likelihood is multiplied by it (1 = PR)")
    update_min_d_m: float = unit("m", 0.25, "translation that triggers a filter update")
    update_min_a_rad: float = unit("rad", 0.2, "rotation that triggers a filter update")
    resample_interval: int = unit("", 1, "filter updates between resamplings")
    recovery_alpha_slow: float = unit("", 0.001, "α_slow of Augmented MCL (0 with α_fast 0: no recovery)")
    recovery_alpha_fast: float = unit("", 0.1, "α_fast of Augmented MCL")
    min_valid_beams: int = unit("", 8, "scans with fewer valid beams give a motion-only update")
    initial_sigma_xy_m: float = unit("m", 0.5, "default 1σ of a Gaussian initialisation (nav2 initial_cov)")
    initial_sigma_yaw_rad: float = unit("rad", math.pi / 12.0, "default 1σ of the initial yaw (nav2 initial_cov)")

    def __post_init__(self) -> None:
        for name in ("min_particles", "max_particles", "resample_interval", "min_valid_beams"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ValueError(f"AmclParams.{name} must be an integer >= 1, got {v!r}")
        if self.max_particles < self.min_particles:
            raise ValueError(f"AmclParams.max_particles ({self.max_particles}) must be >= min_particles "
                             f"({self.min_particles})")
        check_positive("AmclParams", kld_err=self.kld_err, bin_xy_m=self.bin_xy_m, bin_yaw_rad=self.bin_yaw_rad,
                       likelihood_exponent=self.likelihood_exponent, initial_sigma_xy_m=self.initial_sigma_xy_m,
                       initial_sigma_yaw_rad=self.initial_sigma_yaw_rad)
        check_non_negative("AmclParams", alpha1=self.alpha1, alpha2=self.alpha2, alpha3=self.alpha3,
                           alpha4=self.alpha4, alpha5=self.alpha5, update_min_d_m=self.update_min_d_m,
                           update_min_a_rad=self.update_min_a_rad)
        if not 0.0 < self.kld_delta < 1.0:
            raise ValueError(f"AmclParams.kld_delta must be in (0, 1), got {self.kld_delta!r}")
        if self.motion_model not in MOTION_MODELS:
            raise ValueError(f"AmclParams.motion_model must be one of {MOTION_MODELS}, got {self.motion_model!r}")
        for name in ("recovery_alpha_slow", "recovery_alpha_fast"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 <= v < 1.0):
                raise ValueError(f"AmclParams.{name} must be in [0, 1), got {v!r}")
        if self.recovery_alpha_slow > 0.0 and self.recovery_alpha_fast <= self.recovery_alpha_slow:
            raise ValueError("AmclParams.recovery_alpha_fast must exceed recovery_alpha_slow")


@dataclass
class AmclCounts:
    """Filter updates, skipped scans (below the update thresholds), motion-only updates (too few beams),
    resamplings, random particles injected by the recovery and invalid inputs."""

    updates: int = 0
    skipped: int = 0
    motion_only: int = 0
    resamples: int = 0
    injected: int = 0
    invalid: int = 0
    last_inject_probability: float = 0.0
    set_sizes: list[int] = field(default_factory=list)


class Amcl:
    """The particle filter (module docstring). ``field``: the map's likelihood field; ``rng``: every random
    draw. Start it with ``initialise`` (Gaussian) or ``initialise_global`` (uniform), then call ``update``
    with each odometry pose and scan."""

    def __init__(self, params: AmclParams, likelihood: LikelihoodField, rng: np.random.Generator) -> None:
        self.params = params
        self.field = likelihood
        self.rng = rng
        self.particles = np.zeros((0, 3))
        self.weights = np.zeros(0)
        self.counts = AmclCounts()
        self._odom_ref: Array | None = None
        self._force = False
        self._since_resample = 0
        self._log_w_slow: float | None = None
        self._log_w_fast: float | None = None
        self._z = _standard_normal_quantile(1.0 - params.kld_delta)
        self._estimate: PoseEstimate2D | None = None
        self._moments: ScanMoments | None = None
        self._injected = np.zeros(0, dtype=bool)  # particles drawn by the recovery at the last resampling
        self._t_us = 0

    # --- initialisation -------------------------------------------------------------------------------------
    @property
    def initialised(self) -> bool:
        return len(self.particles) > 0

    def _reset(self, particles: Array, odom_pose: ArrayLike | None, t_us: int) -> None:
        self.particles = particles
        self.particles[:, 2] = wrap(self.particles[:, 2])
        self.weights = np.full(len(particles), 1.0 / len(particles))
        self._odom_ref = None if odom_pose is None else np.asarray(odom_pose, dtype=float).reshape(3).copy()
        self._force = True
        self._since_resample = 0
        self._log_w_slow = self._log_w_fast = None
        self._t_us = int(t_us)
        self._injected = np.zeros(len(particles), dtype=bool)
        self._moments = None
        self._estimate, _ = self._compute_estimate()

    def initialise(self, mean: ArrayLike, covariance: ArrayLike | None = None, odom_pose: ArrayLike | None = None,
                   t_us: int = 0) -> None:
        """``max_particles`` particles from ``N(mean, covariance)`` (``mean = (x, y, yaw)`` in ``map``; default
        covariance from ``initial_sigma_*``). ``odom_pose`` is the odometry pose at that time (None: the next
        ``update`` takes its pose as the reference)."""
        mu = np.asarray(mean, dtype=float).reshape(3)
        p = self.params
        cov = (np.diag([p.initial_sigma_xy_m**2, p.initial_sigma_xy_m**2, p.initial_sigma_yaw_rad**2])
               if covariance is None else np.asarray(covariance, dtype=float).reshape(3, 3))
        if not (np.all(np.isfinite(mu)) and np.all(np.isfinite(cov))):
            raise ValueError("Amcl.initialise: mean and covariance must be finite")
        cov = 0.5 * (cov + cov.T)
        w, V = np.linalg.eigh(cov)
        L = V * np.sqrt(np.maximum(w, 0.0))
        particles = mu + self.rng.standard_normal((p.max_particles, 3)) @ L.T
        self._reset(particles, odom_pose, t_us)

    def initialise_global(self, odom_pose: ArrayLike | None = None, t_us: int = 0) -> None:
        """Global localisation: ``max_particles`` poses uniform over the free space of the map."""
        self._reset(self.field.sample_free_poses(self.params.max_particles, self.rng), odom_pose, t_us)

    # --- motion model -----------------------------------------------------------------------------------------
    def _motion(self, old: Array, new: Array) -> None:
        p = self.params
        n = len(self.particles)
        dx, dy = new[0] - old[0], new[1] - old[1]
        trans = math.hypot(dx, dy)
        e = self.rng.standard_normal((n, 3))
        th = self.particles[:, 2]
        if p.motion_model == "diff":
            rot1 = 0.0 if trans < 0.01 else float(wrap(math.atan2(dy, dx) - old[2]))
            rot2 = float(wrap(new[2] - old[2] - rot1))
            n1 = min(abs(rot1), abs(float(wrap(rot1 - math.pi))))
            n2 = min(abs(rot2), abs(float(wrap(rot2 - math.pi))))
            r1 = rot1 - e[:, 0] * math.sqrt(p.alpha1 * n1**2 + p.alpha2 * trans**2)
            tr = trans - e[:, 1] * math.sqrt(p.alpha3 * trans**2 + p.alpha4 * (n1**2 + n2**2))
            r2 = rot2 - e[:, 2] * math.sqrt(p.alpha1 * n2**2 + p.alpha2 * trans**2)
            self.particles[:, 0] += tr * np.cos(th + r1)
            self.particles[:, 1] += tr * np.sin(th + r1)
            self.particles[:, 2] = wrap(th + r1 + r2)
            return
        rot = float(wrap(new[2] - old[2]))
        bearing = float(wrap(math.atan2(dy, dx) - old[2])) + th
        tr = trans + e[:, 0] * math.sqrt(p.alpha3 * trans**2 + p.alpha1 * rot**2)
        rt = rot + e[:, 1] * math.sqrt(p.alpha4 * rot**2 + p.alpha2 * trans**2)
        st = e[:, 2] * math.sqrt(p.alpha1 * rot**2 + p.alpha5 * trans**2)
        c, s = np.cos(bearing), np.sin(bearing)
        self.particles[:, 0] += tr * c - st * s
        self.particles[:, 1] += tr * s + st * c
        self.particles[:, 2] = wrap(th + rt)

    # --- measurement ------------------------------------------------------------------------------------------
    def log_likelihoods(self, scan: Scan2D) -> Array:
        """``γ Σ_j log p(z_j | x_i, m)`` of every particle for the valid beams of ``scan``."""
        ends = np.ascontiguousarray(scan.endpoints(), dtype=np.float64)
        out = np.empty(len(self.particles))
        f = self.field
        particle_log_likelihoods(self.particles, ends, f.log_field, f.origin_xy[0], f.origin_xy[1],
                                 1.0 / f.resolution_m, f.log_off_map, out)
        return out * self.params.likelihood_exponent

    def _kld_size(self, idx: NDArray[np.int64]) -> int:
        """KLD set size from the candidate draw ``idx`` (random order)."""
        p = self.params
        q = self.particles[idx]
        bx = np.floor(q[:, 0] / p.bin_xy_m).astype(np.int64)
        by = np.floor(q[:, 1] / p.bin_xy_m).astype(np.int64)
        bt = np.floor((q[:, 2] + math.pi) / p.bin_yaw_rad).astype(np.int64)
        key = (bx * 100_003 + by) * 1_009 + bt
        _, first = np.unique(key, return_index=True)
        is_first = np.zeros(len(key), dtype=bool)
        is_first[first] = True
        k = np.cumsum(is_first)
        need = np.clip(kld_sample_size(k, p.kld_err, self._z), p.min_particles, p.max_particles)
        ok = np.nonzero(np.arange(1, len(key) + 1) >= need)[0]
        return int(ok[0] + 1) if len(ok) else p.max_particles

    def _resample(self, inject_probability: float) -> None:
        p = self.params
        cand = systematic_resample(self.weights, p.max_particles, self.rng)
        n = self._kld_size(self.rng.permutation(cand))
        new = self.particles[systematic_resample(self.weights, n, self.rng)]
        self._injected = np.zeros(n, dtype=bool)
        if inject_probability > 0.0:
            swap = self.rng.random(n) < inject_probability
            k = int(np.count_nonzero(swap))
            if k:
                new[swap] = self.field.sample_free_poses(k, self.rng)
                self.counts.injected += k
                self._injected = swap
        self.particles = new
        self.weights = np.full(n, 1.0 / n)
        self.counts.resamples += 1
        self.counts.set_sizes.append(n)

    def _recovery(self, log_w: Array, n_beams: int) -> float:
        """Augmented MCL bookkeeping; returns the injection probability."""
        p = self.params
        if p.recovery_alpha_slow <= 0.0:
            return 0.0
        lb = float(logsumexp(log_w + np.log(self.weights))) / max(n_beams, 1) / p.likelihood_exponent
        if self._log_w_slow is None or self._log_w_fast is None:
            self._log_w_slow = self._log_w_fast = lb
            return 0.0
        a_s, a_f = p.recovery_alpha_slow, p.recovery_alpha_fast
        self._log_w_slow = float(np.logaddexp(math.log1p(-a_s) + self._log_w_slow, math.log(a_s) + lb))
        self._log_w_fast = float(np.logaddexp(math.log1p(-a_f) + self._log_w_fast, math.log(a_f) + lb))
        return max(0.0, 1.0 - math.exp(self._log_w_fast - self._log_w_slow))

    # --- the filter step --------------------------------------------------------------------------------------
    def update(self, odom_pose: ArrayLike, scan: Scan2D | None, t_us: int | None = None) -> bool:
        """One AMCL step with the odometry pose ``(x, y, yaw)`` in ``odom`` and the scan taken there (None: no
        scan). Returns True when the filter was updated with the scan (then ``estimate`` is new)."""
        o = np.asarray(odom_pose, dtype=float).reshape(3)
        t = int(t_us) if t_us is not None else (int(scan.t_us) if scan is not None else self._t_us)
        if not self.initialised:
            self.counts.invalid += 1
            log.warning("Amcl: update before initialisation; ignored")
            return False
        if not np.all(np.isfinite(o)):
            self.counts.invalid += 1
            log.warning("Amcl: non-finite odometry pose; ignored")
            return False
        if self._odom_ref is None:
            self._odom_ref = o.copy()
        d = math.hypot(o[0] - self._odom_ref[0], o[1] - self._odom_ref[1])
        a = abs(float(wrap(o[2] - self._odom_ref[2])))
        p = self.params
        if not (self._force or d >= p.update_min_d_m or a >= p.update_min_a_rad):
            self.counts.skipped += 1
            return False
        self._motion(self._odom_ref, o)
        self._odom_ref = o.copy()
        self._t_us = t
        if scan is None or scan.n_valid < p.min_valid_beams:
            self.counts.motion_only += 1
            self._estimate, _ = self._compute_estimate()
            self._moments = None
            return False
        self._force = False
        log_w = self.log_likelihoods(scan)
        inject = self._recovery(log_w, scan.n_valid)
        w_prior = self.weights
        lw = log_w + np.log(self.weights)
        lw -= lw.max()
        w = np.exp(lw)
        self.weights = w / w.sum()
        self.counts.updates += 1
        self._since_resample += 1
        self._estimate, sel = self._compute_estimate()  # from the weighted set, before resampling
        self._moments = self._scan_moments(w_prior, sel & ~self._injected)
        self._injected = np.zeros(len(self.particles), dtype=bool)  # weighted by a scan now: AMCL's own
        if self._since_resample >= p.resample_interval:
            self._resample(inject)
            self._since_resample = 0
            self.counts.last_inject_probability = inject
        return True

    # --- outputs ----------------------------------------------------------------------------------------------
    def _scan_moments(self, w_prior: Array, sel: NDArray[np.bool_]) -> ScanMoments | None:
        """The moments of the particles ``sel`` with the weights before (``w_prior``) and after the scan."""
        q = self.particles[sel]
        wa, wb = w_prior[sel], self.weights[sel]
        sa, sb = float(wa.sum()), float(wb.sum())
        if len(q) < 2 or not (sa > 0.0 and sb > 0.0):
            return None
        wa, wb = wa / sa, wb / sb
        ma, ca = weighted_moments(q, wa)
        mb, cb = weighted_moments(q, wb)
        odom = self._odom_ref.copy() if self._odom_ref is not None else np.full(3, np.nan)
        return ScanMoments(self._t_us, ma, ca, mb, cb, len(q), 1.0 / float(wa @ wa), 1.0 / float(wb @ wb), odom)

    def _compute_estimate(self) -> tuple[PoseEstimate2D, NDArray[np.bool_]]:
        """The estimate (module docstring) and the mask of the particles of its cluster."""
        p = self.params
        q, w = self.particles, self.weights
        ox, oy, x1, y1 = self.field.grid.extent_xy
        nx = max(1, math.ceil((x1 - ox) / p.bin_xy_m))
        ny = max(1, math.ceil((y1 - oy) / p.bin_xy_m))
        ix = np.clip(np.floor((q[:, 0] - ox) / p.bin_xy_m).astype(np.int64), 0, nx - 1)
        iy = np.clip(np.floor((q[:, 1] - oy) / p.bin_xy_m).astype(np.int64), 0, ny - 1)
        occupied = np.bincount(ix * ny + iy, minlength=nx * ny).reshape(nx, ny) > 0
        labels, n_lab = label(occupied, structure=np.ones((3, 3), dtype=int))
        lab = labels[ix, iy]
        share = np.bincount(lab, weights=w, minlength=n_lab + 1)
        best = int(np.argmax(share[1:]) + 1) if n_lab else 0
        sel = lab == best
        mean, cov = weighted_moments(q[sel], w[sel] / max(share[best], 1e-300))
        odom = self._odom_ref.copy() if self._odom_ref is not None else np.full(3, np.nan)
        return PoseEstimate2D(self._t_us, mean[0], mean[1], mean[2], cov, float(share[best]), int(n_lab), len(q),
                              odom), sel

    @property
    def estimate(self) -> PoseEstimate2D | None:
        """The last estimate (None before initialisation)."""
        return self._estimate if self.initialised else None

    @property
    def scan_moments(self) -> ScanMoments | None:
        """The prior and posterior moments of the last scan update (module docstring), None after an
        initialisation or a motion-only update (and when the cluster has fewer than 2 usable particles)."""
        return self._moments if self.initialised else None
