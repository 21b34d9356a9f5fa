"""Frame conventions at the boundaries of the stack (thesis §1.1.1, DESIGN.md "Frames").

World frames ``map``/``odom`` are ENU and the body frame ``base_link`` is FLU (x forward, y left, z up);
PX4 internals and MAVLink are NED/FRD; cameras use the optical frame (x right, y down, z forward).
Each conversion is an involution or a fixed rotation, so applying a conversion and its inverse is exact.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uavgnc.core.rotations import Mat3, Quat, Vec3, quat_mul_floats, rotmat_to_quat

# R_NED_ENU: maps ENU components to NED components (swap x/y, negate z). It is its own inverse.
R_NED_ENU: Mat3 = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
# R_FLU_FRD: maps FRD components to FLU components (negate y and z). Its own inverse too.
R_FLU_FRD: Mat3 = np.diag([1.0, -1.0, -1.0])
# R_FLU_OPT: maps optical components (x right, y down, z forward) to FLU components of a camera looking
# along the body x axis.
R_FLU_OPT: Mat3 = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
for _m in (R_NED_ENU, R_FLU_FRD, R_FLU_OPT):
    _m.setflags(write=False)

_Q_NED_ENU: Quat = rotmat_to_quat(R_NED_ENU)
_Q_FLU_FRD: Quat = rotmat_to_quat(R_FLU_FRD)
_Q_FLU_OPT: Quat = rotmat_to_quat(R_FLU_OPT)
_QT_NED_ENU, _QT_FLU_FRD, _QT_FLU_OPT = (tuple(q.tolist()) for q in (_Q_NED_ENU, _Q_FLU_FRD, _Q_FLU_OPT))


def enu_to_ned(v: ArrayLike) -> Vec3:
    """Vector components ENU → NED: ``(e, n, u) → (n, e, -u)``."""
    e, n, u = np.asarray(v, dtype=float).tolist()
    return np.array([n, e, -u])


def ned_to_enu(v: ArrayLike) -> Vec3:
    """Vector components NED → ENU: ``(n, e, d) → (e, n, -d)``."""
    n, e, d = np.asarray(v, dtype=float).tolist()
    return np.array([e, n, -d])


def flu_to_frd(v: ArrayLike) -> Vec3:
    """Body vector components FLU → FRD: ``(x, y, z) → (x, -y, -z)``."""
    x, y, z = np.asarray(v, dtype=float).tolist()
    return np.array([x, -y, -z])


def frd_to_flu(v: ArrayLike) -> Vec3:
    """Body vector components FRD → FLU: ``(x, y, z) → (x, -y, -z)``."""
    return flu_to_frd(v)


def optical_to_flu(v: ArrayLike) -> Vec3:
    """Camera optical components (x right, y down, z forward) → FLU components of the same camera body."""
    return R_FLU_OPT @ np.asarray(v, dtype=float)


def flu_to_optical(v: ArrayLike) -> Vec3:
    """FLU components → camera optical components (x right, y down, z forward)."""
    return R_FLU_OPT.T @ np.asarray(v, dtype=float)


def quat_enu_flu_to_ned_frd(q_enu_flu: ArrayLike) -> Quat:
    """Attitude of an FLU body in ENU → attitude of the FRD body in NED: ``q_NED_ENU ⊗ q ⊗ q_FLU_FRD``."""
    q = np.asarray(q_enu_flu, dtype=float).tolist()
    return np.array(quat_mul_floats(quat_mul_floats(_QT_NED_ENU, q), _QT_FLU_FRD))


def quat_ned_frd_to_enu_flu(q_ned_frd: ArrayLike) -> Quat:
    """Attitude of an FRD body in NED → attitude of the FLU body in ENU (inverse of the above)."""
    # Both fixed rotations are 180° turns, hence their own inverses: the same product.
    return quat_enu_flu_to_ned_frd(q_ned_frd)


def quat_body_to_optical(q_w_flu: ArrayLike) -> Quat:
    """Attitude of a camera's optical frame given the attitude of its FLU mount: ``q_W_FLU ⊗ q_FLU_OPT``."""
    return np.array(quat_mul_floats(np.asarray(q_w_flu, dtype=float).tolist(), _QT_FLU_OPT))
