"""Quaternion attitude P controller (eq. 1.53–1.54, thesis Fig. 1.8).

    q_e = q̂* ⊗ q_0                     (eq. 1.54, error in the current body frame)
    ω_0 = K_P,Ψ sgn(q_e,w) q_e,v       (eq. 1.53, K per body axis)

``sgn(q_e,w)`` picks the shorter of the two rotations that q_e and −q_e describe, so the controller never
unwinds. Here ``sgn(0) = +1``: at exactly π the choice is fixed instead of flipping with the sign of
rounding noise (no chattering).

Gain units: q_e,v = sin(θ/2) u ≈ (θ/2) u, so K [1/s] acts on half the angle. PX4 applies its MC_ROLL_P to
``2 q_e,v`` (≈ θ); ``K = 2 × MC_ROLL_P`` gives the same response (defaults: 2 × 6.5 = 13 for roll and
pitch, 2 × 2.8 = 5.6 for yaw, i.e. an angle bandwidth of ~6.5 rad/s, a third of the ~22 rad/s rate loop).

Optional yaw weighting (PX4 MC_YAW_WEIGHT): with ``yaw_weight`` w < 1 the thrust-axis (roll/pitch) part
of the error is corrected first and only a fraction w of the remaining yaw rotation is mixed back, the yaw
gain being divided by w so that small yaw errors keep their bandwidth. ``w = 1`` is eq. 1.53 as written.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.params import check_positive, unit
from uavgnc.core.rotations import quat_mul_floats


@dataclass(frozen=True)
class AttitudeControlParams:
    """Gains K_P,Ψ per body axis (FLU) on q_e,v [1/s], yaw weighting and body-rate limits (PX4 defaults)."""

    gain_roll: float = unit("1/s", 13.0, "K on q_e,x (= 2 × PX4 MC_ROLL_P 6.5)")
    gain_pitch: float = unit("1/s", 13.0, "K on q_e,y (= 2 × PX4 MC_PITCH_P 6.5)")
    gain_yaw: float = unit("1/s", 5.6, "K on q_e,z (= 2 × PX4 MC_YAW_P 2.8)")
    yaw_weight: float = unit("-", 1.0, "yaw priority w ∈ (0, 1]; 1 = plain eq. 1.53 (PX4 MC_YAW_WEIGHT 0.4)")
    max_rate_roll_rad_s: float = unit("rad/s", math.radians(220.0), "|ω_0,x| limit (PX4 MC_ROLLRATE_MAX)")
    max_rate_pitch_rad_s: float = unit("rad/s", math.radians(220.0), "|ω_0,y| limit (PX4 MC_PITCHRATE_MAX)")
    max_rate_yaw_rad_s: float = unit("rad/s", math.radians(200.0), "|ω_0,z| limit (PX4 MC_YAWRATE_MAX)")

    def __post_init__(self) -> None:
        check_positive(
            type(self).__name__,
            gain_roll=self.gain_roll,
            gain_pitch=self.gain_pitch,
            gain_yaw=self.gain_yaw,
            yaw_weight=self.yaw_weight,
            max_rate_roll_rad_s=self.max_rate_roll_rad_s,
            max_rate_pitch_rad_s=self.max_rate_pitch_rad_s,
            max_rate_yaw_rad_s=self.max_rate_yaw_rad_s,
        )
        if self.yaw_weight > 1.0:
            raise ValueError(f"{type(self).__name__}.yaw_weight must be in (0, 1], got {self.yaw_weight!r}")


def _clamp(x: float, limit: float) -> float:
    """``min(max(x, −limit), limit)``."""
    x = -limit if -limit > x else x
    return limit if limit < x else x


def _body_z(q: tuple[float, ...]) -> tuple[float, float, float]:
    """Third column of R{q}: the body z axis in the world frame."""
    w, x, y, z = q
    return 2.0 * (x * z + w * y), 2.0 * (y * z - w * x), w * w - x * x - y * y + z * z


def _quat_between(a: tuple[float, float, float], b: tuple[float, float, float]) -> tuple[float, ...]:
    """Shortest-arc unit quaternion rotating unit vector ``a`` onto unit vector ``b`` (PX4 Quaternion(a, b))."""
    cx, cy, cz = a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]
    d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    if d < -1.0 + 1e-9 and cx * cx + cy * cy + cz * cz < 1e-12:
        # Opposite vectors: half-turn about any axis orthogonal to a.
        ax = (1.0, 0.0, 0.0) if abs(a[0]) < 0.9 else (0.0, 1.0, 0.0)
        cx, cy, cz = a[1] * ax[2] - a[2] * ax[1], a[2] * ax[0] - a[0] * ax[2], a[0] * ax[1] - a[1] * ax[0]
        n = math.sqrt(cx * cx + cy * cy + cz * cz)
        return 0.0, cx / n, cy / n, cz / n
    w = d + 1.0
    n = math.sqrt(w * w + cx * cx + cy * cy + cz * cz)
    return w / n, cx / n, cy / n, cz / n


class AttitudeController:
    """ω_0 from the estimated and desired attitude (eq. 1.53–1.54), plus a body-rate feed-forward.

    Args:
        params: gains and limits.
    """

    def __init__(self, params: AttitudeControlParams | None = None) -> None:
        self.params = params = params or AttitudeControlParams()
        w = params.yaw_weight
        self._gain = (params.gain_roll, params.gain_pitch, params.gain_yaw / w)
        self._lim = (params.max_rate_roll_rad_s, params.max_rate_pitch_rad_s, params.max_rate_yaw_rad_s)
        self._weighted = w < 1.0
        self._qe: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)

    @property
    def error_quat(self) -> NDArray[np.float64]:
        """q_e of the latest update (eq. 1.54), (w, x, y, z)."""
        return np.array(self._qe)

    def _yaw_weighted(self, q: tuple[float, ...], qd: tuple[float, ...]) -> tuple[float, ...]:
        """PX4's reduced attitude: full thrust-axis correction, yaw rotation scaled by the yaw weight."""
        red = _quat_between(_body_z(q), _body_z(qd))
        if abs(red[1]) > 1.0 - 1e-5 or abs(red[2]) > 1.0 - 1e-5:
            return qd  # thrust axis to be flipped: the reduced attitude is ill-defined, use the full one
        qd_red = quat_mul_floats(red, q)
        mix = quat_mul_floats((qd_red[0], -qd_red[1], -qd_red[2], -qd_red[3]), qd)
        if mix[0] < 0.0:
            mix = (-mix[0], -mix[1], -mix[2], -mix[3])
        mw, mz = min(max(mix[0], -1.0), 1.0), min(max(mix[3], -1.0), 1.0)
        w = self.params.yaw_weight
        return quat_mul_floats(qd_red, (math.cos(w * math.acos(mw)), 0.0, 0.0, math.sin(w * math.asin(mz))))

    def rate_setpoint(
        self,
        attitude: Sequence[float],
        attitude_setpoint: Sequence[float],
        rate_feedforward: Sequence[float] | None = None,
    ) -> tuple[float, float, float]:
        """``update`` on plain floats (the flight controller's 250 Hz path): ω_0 (x, y, z) [rad/s]."""
        qh, q0 = attitude, attitude_setpoint
        if self._weighted:
            q0 = self._yaw_weighted(qh, q0)
        qe = quat_mul_floats((qh[0], -qh[1], -qh[2], -qh[3]), q0)  # eq. 1.54
        self._qe = qe
        sgn = 1.0 if qe[0] >= 0.0 else -1.0  # sgn(0) = +1
        kx, ky, kz = self._gain
        ox, oy, oz = sgn * kx * qe[1], sgn * ky * qe[2], sgn * kz * qe[3]  # eq. 1.53
        if rate_feedforward is not None:
            fx, fy, fz = rate_feedforward
            if fx != 0.0 or fy != 0.0 or fz != 0.0:
                # ω_ff in the current body frame: R{q_e} ω_ff (q_e = q_B,B0).
                t = quat_mul_floats(quat_mul_floats(qe, (0.0, fx, fy, fz)), (qe[0], -qe[1], -qe[2], -qe[3]))
                ox, oy, oz = ox + t[1], oy + t[2], oz + t[3]
        lx, ly, lz = self._lim
        return _clamp(ox, lx), _clamp(oy, ly), _clamp(oz, lz)

    def update(
        self, attitude: ArrayLike, attitude_setpoint: ArrayLike, rate_feedforward: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """Body-rate set-point ω_0 [rad/s] (FLU).

        Args:
            attitude: estimated q̂ = q_IB (w, x, y, z).
            attitude_setpoint: desired q_0 (w, x, y, z).
            rate_feedforward: body rate [rad/s] in the *desired* body frame (``AttitudeSetpoint.body_rate``),
                rotated into the current body frame before it is added.
        """
        qh = tuple(np.asarray(attitude, dtype=float).tolist())
        q0 = tuple(np.asarray(attitude_setpoint, dtype=float).tolist())
        ff = None if rate_feedforward is None else tuple(np.asarray(rate_feedforward, dtype=float).tolist())
        return np.array(self.rate_setpoint(qh, q0, ff))
