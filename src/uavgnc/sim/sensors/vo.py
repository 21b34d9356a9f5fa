"""Visual odometry like the ZED VO of thesis §4.2.2: pose in the drifting ``odom`` frame, body twist, covariance.

Position error per axis: the eq. 3.45–3.47 model (``core.vo_model.VoErrorModel``, stepped by
``noise.VoErrorProcess``; defaults of §3.5.3: K is the rate random walk, N the white output noise, Q_B/T_B the
Gauss–Markov state), added in ``odom``. The same model file configures the companion filters.

**Speed and altitude (§3.5.4).** Only the RRW depends significantly on the flight conditions: speed and
altitude (Table 3.2, p ≤ 0.0005; the ARW altitude effect of Table 3.3 has p = 0.054 and is larger than run 9's
own response, so it is not modelled; GM has no significant effect). The ANOVA response is
``y = √(Σ_axes K²)``; in a 2⁴ design (16 runs) a main effect E has ``SS = 16 E²/4``, so Table 3.2 gives
``E_alt = √(0.00137/4) = 0.0185`` and ``E_speed = √(0.0037/4) = 0.0304`` m/√s. The §3.5.3 values come from run 9
(1 m, 0.2 rad/s on the 1 m circle = 0.2 m/s): ``y₉ = √3 K = 0.0161``. With the additive main-effects model the
ANOVA supports (Altitude × Speed p = 0.16), ``K(v, h) = K (1 + ξ_h E_alt/y₉ + ξ_v E_speed/y₉)`` where
ξ ∈ [0, 1] interpolates linearly between the factor levels (1 → 2 m, 0.2 → 0.6 m/s) and is clamped outside:
×2.15 at 2 m, ×2.89 at 0.6 m/s, ×4.05 with both.

**Yaw drift (Fig. 4.7: a few degrees in ~10 min).** ``ψ_d = b t + random walk``, b ~ N(0, σ_b²) per run; it
rotates ``odom`` about the vertical through its origin: ``p_O = R_z(ψ_d)ᵀ (p_M − t_MO) + e``,
``q_OB = q_z(−ψ_d) ⊗ q_MB``. ``odom`` starts at the first pose, ENU-aligned (thesis Assumption 1, R_MO ≈ I).

**Degradation zones (§4.3.7: the texture-less black wall).** Each zone returns a noise factor (multiplying
the densities N, K, √Q_B and the twist noise) and whether tracking is lost; lost tracking publishes nothing
while the error states keep evolving (with the zone's factor).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from uavgnc.core.messages import Odometry, TransformStamped
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.rotations import quat_exp, quat_mul, quat_to_rotmat, rot_z
from uavgnc.core.vo_model import AxisErrorModel, VoErrorModel
from uavgnc.sim.arena import BLACK_WALL_SEGMENT_XY
from uavgnc.sim.sensors.noise import VoErrorProcess

Array = NDArray[np.float64]

class DegradationZone(Protocol):
    """Where VO degrades: ``effect(p_MB, R_MB) -> (noise factor ≥ 1, tracking lost)``."""

    def effect(self, p_mb: Array, R_mb: Array) -> tuple[float, bool]: ...


@dataclass(frozen=True)
class BoxZone:
    """Axis-aligned region (map frame) where the noise is multiplied by ``noise_factor`` (or VO is lost)."""

    lo_m: tuple[float, float, float]
    hi_m: tuple[float, float, float]
    noise_factor: float = 5.0
    lost: bool = False

    def effect(self, p_mb: Array, R_mb: Array) -> tuple[float, bool]:
        inside = bool(np.all(p_mb >= self.lo_m) and np.all(p_mb <= self.hi_m))
        return (self.noise_factor, self.lost) if inside else (1.0, False)


@dataclass(frozen=True)
class WallZone:
    """A texture-less vertical wall from ``start_xy`` to ``end_xy`` [m], ``height_m`` tall.

    Closer than ``degrade_distance_m`` the noise factor grows linearly from 1 to ``noise_factor`` at
    ``lost_distance_m``; closer than that tracking is lost. With ``min_facing_cos`` > −1 the wall counts only
    while the camera (body x, horizontal) points toward it within ``acos(min_facing_cos)``.
    """

    start_xy: tuple[float, float]
    end_xy: tuple[float, float]
    height_m: float = 3.0
    degrade_distance_m: float = 3.0
    lost_distance_m: float = 1.0
    noise_factor: float = 5.0
    min_facing_cos: float = -1.0

    def __post_init__(self) -> None:
        check_positive("WallZone", degrade_distance_m=self.degrade_distance_m, noise_factor=self.noise_factor)
        check_non_negative("WallZone", lost_distance_m=self.lost_distance_m)
        if self.lost_distance_m >= self.degrade_distance_m:
            raise ValueError("WallZone.lost_distance_m must be < degrade_distance_m")

    def nearest_point(self, p: Array) -> Array:
        a, b = np.asarray(self.start_xy, dtype=float), np.asarray(self.end_xy, dtype=float)
        ab = b - a
        s = float(np.clip(np.dot(p[:2] - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
        xy = a + s * ab
        return np.array([xy[0], xy[1], min(max(float(p[2]), 0.0), self.height_m)])

    def effect(self, p_mb: Array, R_mb: Array) -> tuple[float, bool]:
        q = self.nearest_point(p_mb)
        d = float(np.linalg.norm(q - p_mb))
        if d >= self.degrade_distance_m:
            return 1.0, False
        if self.min_facing_cos > -1.0:
            fwd, to_wall = R_mb[:2, 0], (q - p_mb)[:2]
            n = float(np.linalg.norm(fwd) * np.linalg.norm(to_wall))
            if n > 1e-9 and float(np.dot(fwd, to_wall)) / n < self.min_facing_cos:
                return 1.0, False
        if d <= self.lost_distance_m:
            return self.noise_factor, True
        s = (self.degrade_distance_m - d) / (self.degrade_distance_m - self.lost_distance_m)
        return 1.0 + (self.noise_factor - 1.0) * s, False


#: The LDC black wall segment on the south net, x ∈ [−10, −2] (ARENAS.md, thesis §4.3.7).
LDC_BLACK_WALL = WallZone(*BLACK_WALL_SEGMENT_XY)


@dataclass(frozen=True)
class VoParams:
    """ZED visual odometry (thesis §4.2.2, Chapter 3).

    Error model: §3.5.3. Speed/altitude levels and gains: §3.5.4 (module docstring). Yaw drift: Fig. 4.7
    (σ of ψ_d at 600 s ≈ √(3² + 1.4²) ≈ 3.3°). Latency, twist and attitude noise: assumed (the thesis fuses only
    VO position and yaw). 30 Hz: the ZED's VGA frame rate (the Chapter 3 campaign ran at 15 fps).
    """

    rate_hz: float = unit("Hz", 30.0, "output rate")
    latency_s: float = unit("s", 0.05, "delivery delay (assumed: ~1.5 frames)")
    error: VoErrorModel = field(default=VoErrorModel(), metadata={
        "unit": "", "doc": "position error (§3.5.3), heading drift (Fig. 4.7) and condition scaling (§3.5.4)"})
    attitude_noise_rad: float = unit("rad", 0.002, "white attitude noise per axis")
    velocity_noise_m_s: float = unit("m/s", 0.02, "white body-velocity noise per axis")
    angular_rate_noise_rad_s: float = unit("rad/s", 0.005, "white body-rate noise per axis")
    zones: tuple[BoxZone | WallZone, ...] = unit("", (), "degradation zones (e.g. LDC_BLACK_WALL)")
    frame_id: str = unit("", "odom", "pose frame")
    child_frame_id: str = unit("", "base_link", "twist frame")

    def __post_init__(self) -> None:
        check_positive("VoParams", rate_hz=self.rate_hz)
        check_non_negative("VoParams", latency_s=self.latency_s, attitude_noise_rad=self.attitude_noise_rad,
                           velocity_noise_m_s=self.velocity_noise_m_s,
                           angular_rate_noise_rad_s=self.angular_rate_noise_rad_s)


def rrw_condition_factor(params: VoParams, speed_m_s: float, altitude_m: float) -> float:
    """Multiplier of K at a speed [m/s] and altitude [m] (§3.5.4 main effects, module docstring)."""
    return params.error.conditions.k_factor(speed_m_s, altitude_m)


def zone_effect(zones: tuple[DegradationZone, ...], p_mb: Array, R_mb: Array) -> tuple[float, bool]:
    """Largest noise factor of the zones and whether any of them loses tracking."""
    factor, lost = 1.0, False
    for z in zones:
        f, lo = z.effect(p_mb, R_mb)
        factor, lost = max(factor, f), lost or lo
    return factor, lost


@dataclass
class _Origin:
    t_us: int
    position: Array = field(default_factory=lambda: np.zeros(3))


class VisualOdometry:
    """Turns the true state into ZED-like odometry; ``measure`` returns None while tracking is lost.

    Per call it draws, in order: the error model's (3, 3) normals, one yaw-walk normal, then 9 pose/twist
    normals, whether or not a message comes out (so the streams do not depend on the zones).
    """

    def __init__(self, params: VoParams, rng: np.random.Generator) -> None:
        self.params = params
        self.rng = rng
        self.error = VoErrorProcess(params.error.axes, rng)
        self.yaw_rate_bias = params.error.yaw.rate_sigma_rad_s * float(rng.standard_normal())
        self.yaw_drift_rad = 0.0
        self.origin: _Origin | None = None
        self.last_t_us: int | None = None
        self.noise_factor = 1.0
        self.tracking = True

    def yaw_drift_variance(self, elapsed_s: float) -> float:
        """Model variance of ψ_d after ``elapsed_s`` [rad²]."""
        return self.params.error.yaw.variance(elapsed_s)

    def measure(self, truth: Odometry) -> Odometry | None:
        """VO output for the true ``base_link`` state ``truth`` (pose in ``map``, twist in the body)."""
        p = self.params
        t = truth.t_us
        if self.origin is None or self.last_t_us is None:
            self.origin = _Origin(t, np.array(truth.position))
            dt = 1.0 / p.rate_hz
        else:
            dt = (t - self.last_t_us) * 1e-6
            if dt <= 0.0:
                raise ValueError(f"VisualOdometry.measure: time went from {self.last_t_us} to {t} us")
        self.last_t_us = t
        R_mb = quat_to_rotmat(truth.orientation)
        v_w = R_mb @ truth.linear_velocity_body
        factor, lost = zone_effect(p.zones, truth.position, R_mb)
        k_scale = factor * rrw_condition_factor(p, float(np.linalg.norm(v_w)), float(truth.position[2]))
        e = self.error.step(dt, self.rng, scale_n=factor, scale_k=k_scale, scale_b=factor)
        self.yaw_drift_rad += (self.yaw_rate_bias * dt + p.error.yaw.random_walk_rad_sqrt_s * math.sqrt(dt)
                               * float(self.rng.standard_normal()))
        w = self.rng.standard_normal((3, 3))
        self.noise_factor, self.tracking = factor, not lost
        if lost:
            return None
        psi = self.yaw_drift_rad
        position = rot_z(psi).T @ (truth.position - self.origin.position) + e
        q_drift = np.array([math.cos(psi / 2), 0.0, 0.0, -math.sin(psi / 2)])
        q = quat_mul(quat_mul(q_drift, truth.orientation), quat_exp(p.attitude_noise_rad * w[0]))
        v_b = truth.linear_velocity_body + factor * p.velocity_noise_m_s * w[1]
        w_b = truth.angular_velocity_body + factor * p.angular_rate_noise_rad_s * w[2]
        att2 = p.attitude_noise_rad**2
        pose_cov = np.diag([*self.error.last_output_var, att2, att2,
                            att2 + self.yaw_drift_variance((t - self.origin.t_us) * 1e-6)])
        sv, sw = factor * p.velocity_noise_m_s, factor * p.angular_rate_noise_rad_s
        twist_cov = np.diag([sv**2] * 3 + [sw**2] * 3)
        return Odometry(t, position, q, v_b, w_b, p.frame_id, p.child_frame_id, pose_cov, twist_cov)

    def map_to_odom(self, t_us: int) -> TransformStamped:
        """True ``map → odom`` (ground truth, for metrics): ``p_M = R_MO (p_O − e_slow) + t_MO``."""
        psi = self.yaw_drift_rad
        origin = np.zeros(3) if self.origin is None else self.origin.position
        R = rot_z(psi)
        return TransformStamped(t_us, "map", self.params.frame_id, origin - R @ self.error.slow_error,
                                np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)]))


def vo_error_series(axis: AxisErrorModel, n_steps: int, rate_hz: float, rng: np.random.Generator,
                    n_axes: int = 3) -> Array:
    """``(n_steps, n_axes)`` position errors of the bare eq. 3.45–3.47 model of ``axis`` on every one of
    ``n_axes`` axes at ``rate_hz`` (no physics)."""
    return VoErrorProcess([axis] * n_axes, rng).sample_path(n_steps, 1.0 / rate_hz, rng)
