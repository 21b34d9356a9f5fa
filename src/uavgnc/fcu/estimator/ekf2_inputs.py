"""EKF2 input samples (NED/FRD) and their conversion from the FLU/ENU bus messages (DESIGN.md frames)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavgnc.core import frames
from uavgnc.core.messages import Odometry, OpticalFlow
from uavgnc.fcu.estimator.ekf2_core import rotmat
from uavgnc.fcu.estimator.ekf2_params import EvNoiseMode

Array = NDArray[np.float64]
GAUSS_PER_TESLA = 1.0e4


def pressure_altitude(pressure_pa: float) -> float:
    """ISA pressure altitude [m] of a static pressure [Pa]."""
    return 44330.77 * (1.0 - (pressure_pa / 101325.0) ** 0.190263)


@dataclass(frozen=True)
class GpsSample:
    """A GPS fix: latitude/longitude [deg], altitude [m] and velocity NED [m/s]."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    vel_ned: Array


@dataclass(frozen=True)
class FlowSample:
    """Rotation-compensated flow rate about the FRD x/y axes [rad/s] and the sensor quality (0…255)."""

    rate_frd: Array  # rotation-compensated flow rate [rad/s]
    quality: int


@dataclass(frozen=True)
class EvSample:
    """External vision: position NED [m], yaw [rad], body velocity FRD [m/s]; None where not measured.

    The variances the source reports, per axis in the same frames (position NED [m²], yaw [rad²], body
    velocity FRD [m²/s²]); None where none is reported (or it is not finite)."""

    pos_ned: Array | None
    yaw: float | None
    vel_body_frd: Array | None
    pos_var_ned: Array | None = None
    yaw_var: float | None = None
    vel_var_frd: Array | None = None


def flow_rate_frd(m: OpticalFlow) -> Array | None:
    """Rotation-compensated flow rate about the FRD x/y axes [rad/s] (A.12–A.13) of an FLU flow message."""
    dt = m.integration_timespan_us * 1e-6
    if dt <= 0.0:
        return None
    comp_flu = (np.asarray(m.pixel_flow_rad) - np.asarray(m.delta_angle_rad)[:2]) / dt
    return np.array([comp_flu[0], -comp_flu[1]])


def _rotated_variances(cov: Array | None, R: Array) -> Array | None:
    """Diagonal of ``R C Rᵀ`` (the variances along the axes of the rotated frame), None if not all finite."""
    if cov is None:
        return None
    var = np.diag(R @ cov @ R.T)
    return var.copy() if bool(np.all(np.isfinite(var))) else None


def vision_sample(m: Odometry) -> EvSample:
    """External-vision position (NED), yaw (3-2-1, of the FRD body in NED) and body velocity (FRD), with the
    variances the message reports: ``pose_covariance`` (ROS: position, then rotations about the fixed axes of
    ``frame_id``, ENU) rotated to NED, and ``twist_covariance`` (the body, FLU) to FRD. The yaw variance is
    that of the rotation about ENU z (= −NED z, the same variance)."""
    q = frames.quat_enu_flu_to_ned_frd(m.orientation)
    yaw = None
    if np.all(np.isfinite(q)):
        R = rotmat(q)
        yaw = math.atan2(R[1, 0], R[0, 0])
    v = frames.flu_to_frd(m.linear_velocity_body)
    p = frames.enu_to_ned(m.position)
    pose_cov, twist_cov = m.pose_covariance, m.twist_covariance
    pos_var = _rotated_variances(None if pose_cov is None else pose_cov[:3, :3], frames.R_NED_ENU)
    rot_var = _rotated_variances(None if pose_cov is None else pose_cov[3:, 3:], frames.R_NED_ENU)
    vel_var = _rotated_variances(None if twist_cov is None else twist_cov[:3, :3], frames.R_FLU_FRD)
    return EvSample(p if np.all(np.isfinite(p)) else None, yaw, v if np.all(np.isfinite(v)) else None,
                    pos_var, None if rot_var is None else float(rot_var[2]), vel_var)


def ev_variance(noise: float, reported: Array | float | None, mode: EvNoiseMode, n: int) -> Array:
    """PX4's vision measurement variance per axis (``EKF2_EV_NOISE_MD``): ``max(noise², reported)`` with
    ``EvNoiseMode.REPORTED`` and a finite report, else ``noise²`` [unit²] (``n`` axes)."""
    param_var = np.full(n, noise * noise)
    if mode is EvNoiseMode.PARAMETER or reported is None:
        return param_var
    reported = np.broadcast_to(np.asarray(reported, dtype=np.float64), (n,))
    if not bool(np.all(np.isfinite(reported))):
        return param_var
    return np.maximum(param_var, reported)
