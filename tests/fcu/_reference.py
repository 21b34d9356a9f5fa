"""Reference implementations for the equivalence tests: the controllers' plain numpy formulation.

These are the straightforward array versions that the float fast paths of ``uavgnc.fcu.control`` replaced
(as of commit 824a38f). The equivalence tests assert that the fast paths give the same numbers, bit for
bit. Each reference takes the same parameter objects as the production class.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.airframe import GRAVITY_M_S2, AirframeGeometry
from uavgnc.core.messages import AttitudeSetpoint, TrajectorySetpoint
from uavgnc.core.rotations import quat_mul_floats as _qmul
from uavgnc.core.rotations import rotmat_to_quat, wrap_angle
from uavgnc.fcu.control.allocation import AllocationParams
from uavgnc.fcu.control.attitude import AttitudeControlParams, _body_z, _quat_between
from uavgnc.fcu.control.position import PositionControlParams
from uavgnc.fcu.control.rate import RateControlParams

_WEAK = 0.2
_EPS = 1e-9


# --- allocation ------------------------------------------------------------------------------------------
class ReferenceAllocator:
    """PX4 sequential desaturation on numpy arrays; ``allocate`` returns (u, f, B f, sat +, sat −)."""

    def __init__(self, geometry: AirframeGeometry, params: AllocationParams | None = None) -> None:
        self.params = params or AllocationParams()
        self.effectiveness = geometry.effectiveness_matrix()
        self.mixer = np.linalg.pinv(self.effectiveness)
        self._f_max = geometry.max_thrust_per_rotor_n
        self._mix_u = self.mixer / self._f_max
        self._cols = [np.ascontiguousarray(self._mix_u[:, j]) for j in range(4)]
        self._strong = [np.abs(c) >= _WEAK * np.max(np.abs(c)) for c in self._cols]
        self._sign_b = np.sign(np.where(np.abs(self.effectiveness) > 1e-12, self.effectiveness, 0.0))

    @staticmethod
    def _gain(u: NDArray[np.float64], v: NDArray[np.float64], strong: NDArray[np.bool_], lo: float, hi: float) -> float:
        k_min = k_max = 0.0
        for i in np.flatnonzero(strong):
            if u[i] < lo:
                k = (lo - u[i]) / v[i]
            elif u[i] > hi:
                k = (hi - u[i]) / v[i]
            else:
                continue
            k_min, k_max = min(k_min, k), max(k_max, k)
        return k_min + k_max

    def _desaturate(self, u: NDArray[np.float64], j: int, lo: float, hi: float, reduce_only: bool = False) -> None:
        v, strong = self._cols[j], self._strong[j]
        k = self._gain(u, v, strong, lo, hi)
        if reduce_only and k > 0.0:
            return
        u += k * v
        k = self._gain(u, v, strong, lo, hi)
        if reduce_only and k > 0.0:
            return
        u += 0.5 * k * v

    def allocate(self, thrust_n: float, torque_nm: ArrayLike, min_command: float = 0.0):
        tx, ty, tz = (float(v) for v in np.asarray(torque_nm, dtype=float))
        lo, hi = float(min_command), 1.0
        c = self._cols
        u = c[0] * float(thrust_n) + c[1] * tx + c[2] * ty
        self._desaturate(u, 0, lo, hi, reduce_only=not self.params.airmode)
        self._desaturate(u, 1, lo, hi)
        self._desaturate(u, 2, lo, hi)
        u += c[3] * tz
        self._desaturate(u, 3, lo, hi + (hi - lo) * self.params.yaw_headroom_fraction)
        self._desaturate(u, 0, lo, hi, reduce_only=True)
        self._desaturate(u, 3, lo, hi)
        at_max = u >= hi - _EPS
        at_min = u <= lo + _EPS
        s = self._sign_b
        pos = (s[:, at_max] > 0).any(axis=1) | (s[:, at_min] < 0).any(axis=1)
        neg = (s[:, at_max] < 0).any(axis=1) | (s[:, at_min] > 0).any(axis=1)
        u = np.clip(u, lo, hi)
        f = u * self._f_max
        return u, f, self.effectiveness @ f, tuple(bool(b) for b in pos), tuple(bool(b) for b in neg)


# --- filtered derivative and rate PID ------------------------------------------------------------------
class ReferenceFilteredDerivative:
    """Eq. 1.52, pole-zero matched, on numpy arrays."""

    def __init__(self, gain: ArrayLike, cutoff_rad_s: float) -> None:
        self._gain = np.asarray(gain, dtype=float)
        self._cutoff = float(cutoff_rad_s)
        self._u_prev: NDArray[np.float64] | None = None
        self._y: NDArray[np.float64] | float = 0.0
        self._dt = math.nan
        self._a = 0.0
        self._b = 0.0

    @property
    def output(self) -> NDArray[np.float64]:
        return np.zeros_like(self._gain) + self._y

    def reset(self, u: ArrayLike | None = None) -> None:
        self._u_prev = None if u is None else np.array(u, dtype=float)
        self._y = 0.0

    def update(self, u: ArrayLike, dt: float) -> NDArray[np.float64]:
        u = np.array(u, dtype=float)
        if self._u_prev is None or not dt > 0.0:
            self._u_prev = u
            return self.output
        if dt != self._dt:
            self._dt = dt
            self._a = math.exp(-self._cutoff * dt)
            self._b = (1.0 - self._a) / dt
        self._y = self._a * self._y + self._gain * (self._b * (u - self._u_prev))
        self._u_prev = u
        return self.output


class ReferenceRateController:
    """Eq. 1.55 with conditional integration, on numpy arrays."""

    def __init__(self, params: RateControlParams, inertia_diag_kg_m2: Sequence[float]) -> None:
        p = self.params = params
        self._j = np.array([float(v) for v in inertia_diag_kg_m2])
        self._kp = np.array([p.p_roll, p.p_pitch, p.p_yaw])
        self._ki = np.array([p.i_roll, p.i_pitch, p.i_yaw])
        lim_rp = p.integrator_limit_roll_pitch_rad_s2
        self._ilim = np.array([lim_rp, lim_rp, p.integrator_limit_yaw_rad_s2])
        self._deriv = ReferenceFilteredDerivative([p.d_roll, p.d_pitch, p.d_yaw], p.d_cutoff_rad_s)
        self.integrator = np.zeros(3)
        self.angular_acceleration_setpoint = np.zeros(3)

    def reset(self, rate: ArrayLike | None = None) -> None:
        self.integrator[:] = 0.0
        self._deriv.reset(rate)

    def update(self, rate_setpoint, rate, dt, saturated_positive=None, saturated_negative=None):
        w = np.asarray(rate, dtype=float)
        e = np.asarray(rate_setpoint, dtype=float) - w
        d = self._deriv.update(w, dt)
        acc = self._kp * e + self.integrator - d
        self.angular_acceleration_setpoint = acc
        if dt > 0.0:
            att = e / self.params.i_attenuation_rate_rad_s
            growth = np.maximum(0.0, 1.0 - att * att) * self._ki * e * dt
            for i in range(3):
                if (saturated_positive is not None and saturated_positive[i] and growth[i] > 0.0) or (
                    saturated_negative is not None and saturated_negative[i] and growth[i] < 0.0
                ):
                    growth[i] = 0.0
            self.integrator = np.clip(self.integrator + growth, -self._ilim, self._ilim)
        return self._j * acc


# --- attitude P ----------------------------------------------------------------------------------------
def reference_attitude(params: AttitudeControlParams, attitude, attitude_setpoint, rate_feedforward=None):
    """Eq. 1.53–1.54 (+ yaw weighting and feed-forward): (ω_0, q_e)."""
    w = params.yaw_weight
    gain = (params.gain_roll, params.gain_pitch, params.gain_yaw / w)
    lim = (params.max_rate_roll_rad_s, params.max_rate_pitch_rad_s, params.max_rate_yaw_rad_s)
    qh = tuple(float(v) for v in np.asarray(attitude, dtype=float))
    q0 = tuple(float(v) for v in np.asarray(attitude_setpoint, dtype=float))
    if w < 1.0:
        red = _quat_between(_body_z(qh), _body_z(q0))
        if not (abs(red[1]) > 1.0 - 1e-5 or abs(red[2]) > 1.0 - 1e-5):
            qd_red = _qmul(red, qh)
            mix = _qmul((qd_red[0], -qd_red[1], -qd_red[2], -qd_red[3]), q0)
            if mix[0] < 0.0:
                mix = (-mix[0], -mix[1], -mix[2], -mix[3])
            mw, mz = min(max(mix[0], -1.0), 1.0), min(max(mix[3], -1.0), 1.0)
            q0 = _qmul(qd_red, (math.cos(w * math.acos(mw)), 0.0, 0.0, math.sin(w * math.asin(mz))))
    qe = _qmul((qh[0], -qh[1], -qh[2], -qh[3]), q0)
    sgn = 1.0 if qe[0] >= 0.0 else -1.0
    out = [sgn * k * e for k, e in zip(gain, qe[1:], strict=True)]
    if rate_feedforward is not None:
        fx, fy, fz = (float(v) for v in np.asarray(rate_feedforward, dtype=float))
        if fx != 0.0 or fy != 0.0 or fz != 0.0:
            t = _qmul(_qmul(qe, (0.0, fx, fy, fz)), (qe[0], -qe[1], -qe[2], -qe[3]))
            out = [o + f for o, f in zip(out, t[1:], strict=True)]
    return np.array([min(max(o, -li), li) for o, li in zip(out, lim, strict=True)]), np.array(qe)


# --- position / velocity P-PID -------------------------------------------------------------------------
def reference_thrust_to_attitude(thrust: ArrayLike, yaw: float) -> NDArray[np.float64]:
    """D.1–D.9 / D.24–D.25 on floats, as a 3 × 3 array."""
    tx, ty, tz = (float(v) for v in np.asarray(thrust, dtype=float))
    n = math.sqrt(tx * tx + ty * ty + tz * tz)
    if n < _EPS or not math.isfinite(n):
        b3x, b3y, b3z = 0.0, 0.0, 1.0
    else:
        b3x, b3y, b3z = tx / n, ty / n, tz / n
    c, s = math.cos(yaw), math.sin(yaw)
    b1x, b1y, b1z = c * b3z, s * b3z, -s * b3y - c * b3x
    if b3z < 0.0:
        b1x, b1y, b1z = -b1x, -b1y, -b1z
    nb1 = math.sqrt(b1x * b1x + b1y * b1y + b1z * b1z)
    if nb1 < 1e-6:
        b2x, b2y, b2z = -b3z * s, b3z * c, b3x * s - b3y * c
        nb2 = math.sqrt(b2x * b2x + b2y * b2y + b2z * b2z)
        b2x, b2y, b2z = b2x / nb2, b2y / nb2, b2z / nb2
        b1x, b1y, b1z = b2y * b3z - b2z * b3y, b2z * b3x - b2x * b3z, b2x * b3y - b2y * b3x
    else:
        b1x, b1y, b1z = b1x / nb1, b1y / nb1, b1z / nb1
    b2x, b2y, b2z = b3y * b1z - b3z * b1y, b3z * b1x - b3x * b1z, b3x * b1y - b3y * b1x
    return np.array([[b1x, b2x, b3x], [b1y, b2y, b3y], [b1z, b2z, b3z]])


class ReferencePositionController:
    """Eq. 1.50–1.52 with limits and anti-windup, on numpy arrays."""

    def __init__(self, params: PositionControlParams, mass_kg: float, max_thrust_n: float) -> None:
        self.params = p = params
        self.mass_kg = float(mass_kg)
        self.max_thrust_n = float(max_thrust_n)
        self._kr = np.array([p.pos_p_xy, p.pos_p_xy, p.pos_p_z])
        self._kp = np.array([p.vel_p_xy, p.vel_p_xy, p.vel_p_z])
        self._ki = np.array([p.vel_i_xy, p.vel_i_xy, p.vel_i_z])
        self._ilim = np.array([p.integrator_limit_xy_m_s2, p.integrator_limit_xy_m_s2, p.integrator_limit_z_m_s2])
        self._t_min = p.min_thrust_fraction * max_thrust_n / mass_kg
        self._t_max = p.max_thrust_fraction * max_thrust_n / mass_kg
        self._xy_margin = p.thrust_xy_margin_fraction * max_thrust_n / mass_kg
        self._tan_tilt = math.tan(p.max_tilt_rad)
        self._deriv = ReferenceFilteredDerivative([p.vel_d_xy, p.vel_d_xy, p.vel_d_z], p.vel_d_cutoff_rad_s)
        self.integrator = np.zeros(3)
        self._yaw_sp: float | None = None
        self.velocity_setpoint = np.full(3, math.nan)
        self.thrust_vector = np.array([0.0, 0.0, GRAVITY_M_S2])
        self.saturated_xy = False
        self.saturated_z = False

    def reset(self, velocity: ArrayLike | None = None, yaw: float | None = None) -> None:
        self.integrator[:] = 0.0
        self._deriv.reset(velocity)
        self._yaw_sp = None if yaw is None else wrap_angle(yaw)

    def velocity_demand(self, setpoint: TrajectorySetpoint, position: ArrayLike) -> NDArray[np.float64]:
        r = np.asarray(position, dtype=float)
        pos, vel, acc = setpoint.position, setpoint.velocity, setpoint.acceleration
        out = np.empty(3)
        for i in range(3):
            if math.isfinite(pos[i]):
                ff = vel[i] if math.isfinite(vel[i]) else 0.0
                out[i] = self._kr[i] * (pos[i] - r[i]) + ff
            elif math.isfinite(vel[i]):
                out[i] = vel[i]
            else:
                out[i] = math.nan if math.isfinite(acc[i]) else 0.0
        return out

    def _update_yaw(self, setpoint: TrajectorySetpoint, yaw: float, dt: float) -> float:
        if self._yaw_sp is None:
            self._yaw_sp = wrap_angle(yaw)
        rate = setpoint.yaw_rate if math.isfinite(setpoint.yaw_rate) else 0.0
        lim = self.params.max_yaw_rate_rad_s
        if math.isfinite(setpoint.yaw):
            self._yaw_sp = wrap_angle(setpoint.yaw)
        elif rate != 0.0:
            rate = min(max(rate, -lim), lim)
            self._yaw_sp = wrap_angle(self._yaw_sp + rate * dt)
        return rate

    def update(self, dt, position, velocity, yaw, setpoint: TrajectorySetpoint, t_us: int = 0) -> AttitudeSetpoint:
        p = self.params
        v = np.asarray(velocity, dtype=float)
        vel_sp = self.velocity_demand(setpoint, position)
        ctrl = np.isfinite(vel_sp)
        if ctrl[0] and ctrl[1]:
            n_xy = math.hypot(vel_sp[0], vel_sp[1])
            if n_xy > p.max_speed_xy_m_s:
                vel_sp[:2] *= p.max_speed_xy_m_s / n_xy
        else:
            for i in (0, 1):
                if ctrl[i]:
                    vel_sp[i] = min(max(vel_sp[i], -p.max_speed_xy_m_s), p.max_speed_xy_m_s)
        if ctrl[2]:
            vel_sp[2] = min(max(vel_sp[2], -p.max_speed_down_m_s), p.max_speed_up_m_s)
        self.velocity_setpoint = vel_sp
        d_term = self._deriv.update(v, dt)
        e_v = np.where(ctrl, vel_sp - v, 0.0)
        acc = np.where(ctrl, self._kp * e_v + self.integrator - d_term, 0.0)
        acc_ff = setpoint.acceleration
        acc = acc + np.where(np.isfinite(acc_ff), acc_ff, 0.0)
        tx, ty, tz = float(acc[0]), float(acc[1]), float(acc[2]) + GRAVITY_M_S2
        sat_z_low = sat_z_high = sat_xy = False
        if tz < self._t_min:
            tz, sat_z_low = self._t_min, True
        t_xy = math.hypot(tx, ty)
        if t_xy * t_xy + tz * tz > self._t_max * self._t_max:
            tz_max = math.sqrt(self._t_max**2 - min(t_xy, self._xy_margin) ** 2)
            if tz > tz_max:
                tz, sat_z_high = tz_max, True
            t_xy_max = math.sqrt(max(self._t_max**2 - tz * tz, 0.0))
            if t_xy > t_xy_max:
                tx, ty, t_xy, sat_xy = tx * t_xy_max / t_xy, ty * t_xy_max / t_xy, t_xy_max, True
        t_xy_tilt = tz * self._tan_tilt
        if t_xy > t_xy_tilt:
            tx, ty, sat_xy = tx * t_xy_tilt / t_xy, ty * t_xy_tilt / t_xy, True
        self.saturated_xy, self.saturated_z = sat_xy, sat_z_low or sat_z_high
        self.thrust_vector = np.array([tx, ty, tz])
        e_int = e_v.copy()
        if (sat_z_low and e_int[2] < 0.0) or (sat_z_high and e_int[2] > 0.0):
            e_int[2] = 0.0
        if sat_xy:
            n_dem = math.hypot(acc[0], acc[1])
            if n_dem > _EPS:
                ux, uy = acc[0] / n_dem, acc[1] / n_dem
                along = e_int[0] * ux + e_int[1] * uy
                if along > 0.0:
                    e_int[0] -= along * ux
                    e_int[1] -= along * uy
        if dt > 0.0:
            self.integrator = np.clip(self.integrator + self._ki * e_int * dt, -self._ilim, self._ilim)
        yaw_rate = self._update_yaw(setpoint, yaw, dt)
        R = reference_thrust_to_attitude(self.thrust_vector, self._yaw_sp)
        thrust_n = self.mass_kg * math.sqrt(tx * tx + ty * ty + tz * tz)
        body_rate = (0.0, 0.0, 0.0)
        if yaw_rate != 0.0:
            c, s = math.cos(self._yaw_sp), math.sin(self._yaw_sp)
            h1_b1 = c * R[0, 0] + s * R[1, 0]
            n_b1 = math.sqrt(max(1.0 - (-s * R[0, 2] + c * R[1, 2]) ** 2, _EPS))
            body_rate = (0.0, 0.0, yaw_rate * h1_b1 / n_b1)
        return AttitudeSetpoint(
            t_us=t_us,
            orientation=rotmat_to_quat(R),
            body_rate=body_rate,
            thrust_n=thrust_n,
            thrust_normalized=thrust_n / self.max_thrust_n,
        )
