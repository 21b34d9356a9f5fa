"""Rotations: Hamilton unit quaternions (w, x, y, z), rotation matrices and Z-Y-X Euler angles.

Thesis §1.1.2. A quaternion ``q_AB`` rotates vectors from frame B to frame A, like ``R_AB``:
``x_A = q_AB ⊗ x_B ⊗ q_AB*`` (eq. 1.20). Scalar first, as in MuJoCo (eq. 1.16); SciPy's order is
(x, y, z, w), so never hand a quaternion of this module to ``scipy.spatial.transform`` unconverted.

All functions are pure and accept a single quaternion/vector (shape (4,) / (3,)).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

Vec3 = NDArray[np.float64]
Quat = NDArray[np.float64]
Mat3 = NDArray[np.float64]

IDENTITY_QUAT: Quat = np.array([1.0, 0.0, 0.0, 0.0])
IDENTITY_QUAT.setflags(write=False)

# Below this rotation angle [rad] the exponential and logarithm use Taylor expansions.
_SMALL_ANGLE = 1e-8


def skew(v: ArrayLike) -> Mat3:
    """Cross-product matrix ``[v]×`` such that ``[v]× u = v × u`` (eq. 1.19)."""
    x, y, z = np.asarray(v, dtype=float).tolist()
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def cross(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """``a × b`` over the last axis of (broadcast) arrays of 3-vectors: ``np.cross``'s products and differences
    in its order (bit-identical, tested), without its axis handling's cost (≈ 10× slower for small arrays)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack((a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0), axis=-1)


def quat_normalize(q: ArrayLike) -> Quat:
    """Unit quaternion along ``q``; raises ``ValueError`` for a zero or non-finite quaternion."""
    q = np.asarray(q, dtype=float)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n == 0.0:
        raise ValueError(f"cannot normalise quaternion {q!r}")
    return q / n


def quat_conj(q: ArrayLike) -> Quat:
    """Conjugate ``q* = [q_w, -q_v]`` (eq. 1.22); the inverse of a unit quaternion."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    return np.array([w, -x, -y, -z])


def quat_mul(p: ArrayLike, q: ArrayLike) -> Quat:
    """Hamilton product ``p ⊗ q`` (eq. 1.21): ``q_AC = q_AB ⊗ q_BC``."""
    return np.array(quat_mul_floats(np.asarray(p, dtype=float).tolist(), np.asarray(q, dtype=float).tolist()))


def quat_mul_floats(p: Sequence[float], q: Sequence[float]) -> tuple[float, float, float, float]:
    """``quat_mul`` on plain floats (``quat_mul`` is this wrapped in arrays): for control-rate paths, where
    numpy's per-call overhead dwarfs 4-vector arithmetic."""
    pw, px, py, pz = p
    qw, qx, qy, qz = q
    return (
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    )


def quat_rotate_floats(q: Sequence[float], v: Sequence[float]) -> tuple[float, float, float]:
    """``quat_rotate`` on plain floats (``quat_rotate`` is this wrapped in arrays)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 q_v × v ; v' = v + w t + q_v × t  (scalar arithmetic: np.cross is slow for one vector)
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)


def quat_to_rotmat(q: ArrayLike) -> Mat3:
    """Rotation matrix ``R{q}`` of a unit quaternion (eq. 1.17)."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    return np.array(
        [
            [w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z],
        ]
    )


def rotmat_to_quat(R: ArrayLike) -> Quat:
    """Unit quaternion with ``w ≥ 0`` of a rotation matrix (Shepperd's method, stable for every angle)."""
    m = np.asarray(R, dtype=float)
    trace = m[0, 0] + m[1, 1] + m[2, 2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(1.0 + trace)
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = 2.0 * math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q = quat_normalize(q)
    return q if q[0] >= 0.0 else -q


def quat_rotate(q: ArrayLike, v: ArrayLike) -> Vec3:
    """Rotate vector ``v`` by ``q``: ``q ⊗ [0, v] ⊗ q*`` (eq. 1.20), computed without forming R."""
    return np.array(quat_rotate_floats(np.asarray(q, dtype=float).tolist(), np.asarray(v, dtype=float).tolist()))


def quat_exp(rotvec: ArrayLike) -> Quat:
    """Quaternion of the rotation vector ``θ u`` [rad]: ``[cos(θ/2), u sin(θ/2)]`` (eq. 1.27–1.28)."""
    v = np.asarray(rotvec, dtype=float)
    angle = float(np.linalg.norm(v))
    if angle < _SMALL_ANGLE:
        return quat_normalize(np.array([1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2]]))
    half = 0.5 * angle
    return np.concatenate(([math.cos(half)], v * (math.sin(half) / angle)))


def quat_log(q: ArrayLike) -> Vec3:
    """Rotation vector ``θ u`` [rad] of a unit quaternion, with ``θ ∈ [0, π]`` (inverse of ``quat_exp``)."""
    q = np.asarray(q, dtype=float)
    if q[0] < 0.0:
        q = -q
    vec_norm = float(np.linalg.norm(q[1:]))
    if vec_norm < _SMALL_ANGLE:
        return 2.0 * q[1:]
    angle = 2.0 * math.atan2(vec_norm, q[0])
    return q[1:] * (angle / vec_norm)


def omega_matrix(omega: ArrayLike) -> NDArray[np.float64]:
    """``Ω(ω)`` of the kinematics ``q̇ = ½ Ω(ω) q`` (eq. 1.24–1.25), ω in the body frame [rad/s].

    Note: this is the matrix of the right product ``q ⊗ [0, ω]``, as eq. 1.23 requires.
    """
    wx, wy, wz = np.asarray(omega, dtype=float).tolist()
    return np.array(
        [
            [0.0, -wx, -wy, -wz],
            [wx, 0.0, wz, -wy],
            [wy, -wz, 0.0, wx],
            [wz, wy, -wx, 0.0],
        ]
    )


def quat_derivative(q: ArrayLike, omega_body: ArrayLike) -> Quat:
    """``q̇ = ½ q ⊗ [0, ω_B]`` (eq. 1.23) for body angular velocity ω_B [rad/s]."""
    return 0.5 * quat_mul(q, np.concatenate(([0.0], np.asarray(omega_body, dtype=float))))


def quat_integrate(q: ArrayLike, omega_body: ArrayLike, dt: float) -> Quat:
    """One exact step of the discrete kinematics ``q_{k+1} = q_k ⊗ q{ω_k Δt}`` (eq. 1.26, 1.28).

    ``omega_body`` [rad/s] is held constant over ``dt`` [s]; the result is renormalised.
    """
    return quat_normalize(quat_mul(q, quat_exp(np.asarray(omega_body, dtype=float) * dt)))


def rot_x(angle: float) -> Mat3:
    """Elementary rotation about the first axis (eq. 1.5) [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> Mat3:
    """Elementary rotation about the second axis (eq. 1.4) [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle: float) -> Mat3:
    """Elementary rotation about the third axis (eq. 1.3) [rad]."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_to_rotmat(roll: float, pitch: float, yaw: float) -> Mat3:
    """Z-Y-X Euler angles [rad] to ``R = R_Z(ψ) R_Y(θ) R_X(φ)`` (eq. 1.6–1.7)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def rotmat_to_euler(R: ArrayLike) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` [rad] of a rotation matrix, eq. 1.11–1.13 with four-quadrant arctangents.

    Ranges as eq. 1.8–1.10. At gimbal lock (pitch = ±π/2) roll is set to zero and yaw absorbs it.
    """
    m = np.asarray(R, dtype=float)
    pitch = math.atan2(-m[2, 0], math.hypot(m[2, 1], m[2, 2]))
    if math.hypot(m[2, 1], m[2, 2]) < 1e-12:
        return 0.0, pitch, math.atan2(-m[0, 1], m[1, 1])
    return math.atan2(m[2, 1], m[2, 2]), pitch, math.atan2(m[1, 0], m[0, 0])


def euler_to_quat(roll: float, pitch: float, yaw: float) -> Quat:
    """Z-Y-X Euler angles [rad] to the unit quaternion ``q_z(ψ) ⊗ q_y(θ) ⊗ q_x(φ)``."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return np.array(
        [
            cy * cp * cr + sy * sp * sr,
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
        ]
    )


def quat_to_euler(q: ArrayLike) -> tuple[float, float, float]:
    """``(roll, pitch, yaw)`` [rad] of a unit quaternion (via eq. 1.11–1.13)."""
    return rotmat_to_euler(quat_to_rotmat(q))


def yaw_of_quat(q: ArrayLike) -> float:
    """Heading ψ [rad] of a unit quaternion: the Z-Y-X yaw, ``atan2(r21, r11)`` (eq. 1.13)."""
    w, x, y, z = np.asarray(q, dtype=float).tolist()
    return math.atan2(2.0 * (x * y + w * z), w * w + x * x - y * y - z * z)


def quat_angle_between(p: ArrayLike, q: ArrayLike) -> float:
    """Smallest rotation angle [rad] taking ``p`` to ``q`` (sign of the quaternions ignored)."""
    d = abs(float(np.dot(np.asarray(p, dtype=float), np.asarray(q, dtype=float))))
    return 2.0 * math.acos(min(1.0, d))


def wrap_angle(angle: float) -> float:
    """Angle wrapped into ``(-π, π]`` [rad]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped
