"""Vision landing on a pad: the PI on the marker position of thesis Fig. 4.13 (§4.2.2), tracked in the descent (§4.3.4).

The landing of the LDC drones (§4.2.2, end): "the initial position set-point p̃_Mi is modified with the output of
a PI controller p_cam. This controller takes as input the error between the drone and the center of the marker,
e_cam ... transformed in the UAV body frame ... applied first for aligning the drone at the marker, keeping its
flight altitude, and then a descent trajectory is commanded, while keeping its position in the plane"; in 2021
(§4.3.4) "the tracking is also employed while descending". The pieces, each a pure function or a small class:

* **geometry** (``pad_centre_in_map``): the marker pose of the down camera ``T_CM`` composed with its mount
  ``T_BC`` and the drone's attitude ``R_MB`` gives the offset of the pad centre from the body origin in the level
  (map-aligned) axes, ``r_M = R_MB (R_BC p_CM + t_BC)`` — roll and pitch included, so a tilted drone does not
  see the pad ``h tan φ`` off; the pad centre in ``map`` is ``p_MB + r_M`` with ``p_MB`` and ``R_MB`` of the
  image's capture time (a camera frame arrives 30 ms late);
* **tracking** (``PadTracker``): a constant-position KF on the pad centre in ``map`` (random walk of PSD ``q``:
  the map frame itself is corrected by the localization filter, §4.3.2), gated by χ² (eq. 4.25) and by the
  distance from the pad's known position. When the marker fills the image below ~0.5 m the last estimate is
  held, which is what lets the tracking go on down to the touchdown;
* **control** (``MarkerPI``): ``e_cam = p̂_pad − p_MB`` (horizontal), ``p_cam = K_p e_cam + K_i ∫ e_cam dt`` with
  an output limit and conditional-integration anti-windup; the set-point is ``p̃_Mi + p_cam``. With the
  position loop ``F(s)`` (F(0) = 1) the error decays as ``(p̃ − p_pad) s / ((1 + K_p) s + K_i)``: time
  constant ``(1 + K_p) / K_i``, no steady-state error (the integral removes the map error of ``p̃``). The gains
  are scalars, so the law is the same in the body and in the level axes (the thesis writes it in B);
* **descent** (``descent_setpoint``): a position ramp with velocity feed-forward down to ``final_height_m``
  above the touchdown height (pad top from the map + the gear's resting height), then a velocity command (as
  §4.4.3's "descent ... providing the FCU with only a velocity command"), faster than the land detector's
  "hit ground" speed so that the flight controller recognises the touchdown;
* **touchdown** (``TouchdownDetector``): the flight controller's land detector (``status.landed``), or, on the
  companion's side, a vertical speed ≈ 0 near the expected height while the descent is commanded.

Values are this project's (the thesis gives the structure, not the gains); units in each field.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.rotations import quat_to_rotmat
from uavgnc.core.transforms import Transform
from uavgnc.nav.gating import GateResult, all_finite, gated_update

Array = NDArray[np.float64]


# --- geometry ------------------------------------------------------------------------------------------------
def marker_offset_in_level(p_CM: ArrayLike, T_BC: Transform, q_MB: ArrayLike) -> Array:
    """Offset [m] of the marker centre from the body origin in the level (map-aligned) axes: ``R_MB (T_BC p_CM)``.

    Args:
        p_CM: marker centre in the camera's optical frame [m] (``MarkerDetection.pose.position``).
        T_BC: the camera's pose in ``base_link``.
        q_MB: the drone's attitude in ``map`` (w, x, y, z) at the image's capture time.
    """
    return quat_to_rotmat(q_MB) @ T_BC.apply(p_CM)


def pad_centre_in_map(p_CM: ArrayLike, T_BC: Transform, p_MB: ArrayLike, q_MB: ArrayLike) -> Array:
    """The marker (pad) centre in ``map`` [m]: ``p_MB + R_MB (R_BC p_CM + t_BC)`` (see the module docstring)."""
    return np.asarray(p_MB, dtype=float) + marker_offset_in_level(p_CM, T_BC, q_MB)


def marker_covariance_in_map(cov_C: ArrayLike, T_BC: Transform, q_MB: ArrayLike) -> Array:
    """The 3 × 3 position covariance [m²] of a detection rotated from the optical frame into ``map`` axes:
    ``R_MC Σ_C R_MCᵀ`` with ``R_MC = R_MB R_BC``."""
    R_MC = quat_to_rotmat(q_MB) @ quat_to_rotmat(T_BC.rotation)
    return R_MC @ np.asarray(cov_C, dtype=float).reshape(3, 3) @ R_MC.T


# --- tracking ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PadTrackerParams:
    """The pad-centre KF (constant position, eq. 4.18–4.25 structure; values this project's)."""

    process_psd_m2_s: float = unit("m²/s", 1e-3, "random-walk PSD of the pad centre in map (map corrections)")
    sigma_floor_m: float = unit("m", 0.02, "1σ added to each detection's own covariance (attitude, timing)")
    fallback_sigma_m: float = unit("m", 0.05, "1σ of a detection without a finite covariance")
    gate_probability: float = unit("", 0.999, "χ² quantile of the innovation gate (eq. 4.25, 3 dof)")
    max_distance_m: float = unit("m", 1.0, "detections farther than this from the known pad centre are rejected")
    reset_after_rejections: int = unit("", 15, "this many gated-out detections in a row re-initialise the track")

    def __post_init__(self) -> None:
        check_positive("PadTrackerParams", process_psd_m2_s=self.process_psd_m2_s,
                       fallback_sigma_m=self.fallback_sigma_m, max_distance_m=self.max_distance_m,
                       reset_after_rejections=self.reset_after_rejections)
        check_non_negative("PadTrackerParams", sigma_floor_m=self.sigma_floor_m)
        if not 0.0 < self.gate_probability < 1.0:
            raise ValueError(f"PadTrackerParams.gate_probability must be in (0, 1), got {self.gate_probability!r}")


class PadTracker:
    """Constant-position KF on the pad centre ``x = p_pad`` [m] in ``map`` (measurement ``y = x + v``, ``H = I``).

    Args:
        params: noise and gates.
        known_centre_m: the pad centre from the map [m] (for the distance gate only: the track starts at the
            first accepted detection, so that it follows what the camera sees, not the map).
    """

    def __init__(self, params: PadTrackerParams, known_centre_m: ArrayLike) -> None:
        self.params = params
        self.known_centre_m = np.asarray(known_centre_m, dtype=float).reshape(3)
        self.x = self.known_centre_m.copy()
        self.P = np.eye(3) * params.max_distance_m**2
        self.t_us: int | None = None
        self.initialised = False
        self.last_fix_us: int | None = None
        self.accepted = 0
        self.rejected = 0
        self._rejected_in_row = 0

    @property
    def position(self) -> Array:
        """The pad centre estimate in ``map`` [m] (the known centre before the first detection)."""
        return self.x.copy()

    def predict(self, t_us: int) -> None:
        """``P += q Δt`` up to ``t_us`` (no-op before the first detection or for an earlier time)."""
        if self.t_us is None or t_us <= self.t_us:
            return
        self.P = self.P + np.eye(3) * self.params.process_psd_m2_s * (t_us - self.t_us) * 1e-6
        self.t_us = int(t_us)

    def update(self, t_us: int, y_M: ArrayLike, R_M: ArrayLike | None = None) -> GateResult:
        """Correct with a measured pad centre ``y_M`` [m] in ``map`` of covariance ``R_M`` [m²] (None: the
        fallback σ); the floor σ² is added to it."""
        p = self.params
        y = np.asarray(y_M, dtype=float).reshape(3)
        R = np.eye(3) * p.fallback_sigma_m**2 if R_M is None or not all_finite(R_M) else \
            np.asarray(R_M, dtype=float).reshape(3, 3)
        R = 0.5 * (R + R.T) + np.eye(3) * p.sigma_floor_m**2
        if not all_finite(y):
            self.rejected += 1
            return GateResult(False, math.nan, math.nan, np.full(3, math.nan), "non-finite measurement")
        if self.t_us is not None and t_us < self.t_us:
            self.rejected += 1
            return GateResult(False, math.nan, math.nan, y - self.x, "time stamp out of order")
        if float(np.linalg.norm(y[:2] - self.known_centre_m[:2])) > p.max_distance_m:
            self.rejected += 1
            return GateResult(False, math.nan, math.nan, y - self.x, "too far from the known pad")
        if not self.initialised or self._rejected_in_row >= p.reset_after_rejections:
            self.x, self.P, self.t_us = y.copy(), R, int(t_us)
            self.initialised, self.last_fix_us, self._rejected_in_row = True, int(t_us), 0
            self.accepted += 1
            return GateResult(True, 0.0, math.nan, np.zeros(3), "initialised")
        self.predict(t_us)
        self.x, self.P, res = gated_update(self.x, self.P, y - self.x, np.eye(3), R, p.gate_probability)
        if res.accepted:
            self.accepted += 1
            self.last_fix_us, self._rejected_in_row = int(t_us), 0
        else:
            self.rejected += 1
            self._rejected_in_row += 1
        return res


# --- control -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MarkerPIParams:
    """The PI of Fig. 4.13 on the horizontal marker error (gains this project's, see the module docstring)."""

    kp: float = unit("-", 0.5, "proportional gain K_p (position offset per metre of error)")
    ki: float = unit("1/s", 0.4, "integral gain K_i: with K_p, error time constant (1 + K_p) / K_i = 3.75 s")
    max_offset_m: float = unit("m", 0.5, "limit on |p_cam| (and on the integral): half the pad side")

    def __post_init__(self) -> None:
        check_non_negative("MarkerPIParams", kp=self.kp, ki=self.ki)
        check_positive("MarkerPIParams", max_offset_m=self.max_offset_m)


class MarkerPI:
    """``p_cam = sat(K_p e + I)``, ``I ← I + K_i e Δt`` (forward Euler), 2-D; anti-windup by conditional
    integration: the integral step is skipped when the unsaturated output exceeds ``max_offset_m`` and the step
    would grow ``|I|``; ``|I|`` is itself kept within the limit. ``sat`` scales the vector to the limit norm
    (its direction is kept)."""

    def __init__(self, params: MarkerPIParams | None = None) -> None:
        self.params = params or MarkerPIParams()
        self.integral = np.zeros(2)
        self.output = np.zeros(2)
        self.saturated = False

    def reset(self) -> None:
        self.integral = np.zeros(2)
        self.output = np.zeros(2)
        self.saturated = False

    def update(self, error_m: ArrayLike, dt_s: float) -> Array:
        """One step with the horizontal error ``e_cam`` [m] (pad minus drone) over ``dt_s`` [s]; returns
        ``p_cam`` [m]."""
        p = self.params
        e = np.asarray(error_m, dtype=float).reshape(-1)[:2]
        if not (all_finite(e) and math.isfinite(dt_s) and dt_s >= 0.0):
            raise ValueError(f"MarkerPI.update needs a finite error and dt >= 0, got {e!r}, {dt_s!r}")
        candidate = self.integral + p.ki * e * dt_s
        v = p.kp * e + candidate
        limit = p.max_offset_m
        if not (float(np.linalg.norm(v)) > limit and np.linalg.norm(candidate) > np.linalg.norm(self.integral)):
            n = float(np.linalg.norm(candidate))
            self.integral = candidate if n <= limit else candidate * (limit / n)
        v = p.kp * e + self.integral
        n = float(np.linalg.norm(v))
        self.saturated = n > limit
        self.output = v * (limit / n) if self.saturated else v
        return self.output.copy()


# --- descent -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class DescentParams:
    """The descent after the alignment (§4.2.2 "a descent trajectory is commanded"; §4.4.3 velocity command)."""

    speed_m_s: float = unit("m/s", 0.4, "speed of the position ramp")
    final_height_m: float = unit("m", 0.3, "height above the touchdown height where the velocity descent starts")
    final_speed_m_s: float = unit("m/s", 0.3, "velocity command of the last part (above the land detector's "
                                  "hit-ground 0.2 m/s)")

    def __post_init__(self) -> None:
        check_positive("DescentParams", speed_m_s=self.speed_m_s, final_speed_m_s=self.final_speed_m_s)
        check_non_negative("DescentParams", final_height_m=self.final_height_m)


def descent_setpoint(tau_s: float, z_start_m: float, z_touch_m: float, params: DescentParams) -> tuple[float, float]:
    """Vertical set-point ``(z, v_z)`` [m, m/s] at ``tau_s`` [s] into the descent from ``z_start_m``.

    ``z = z_start − v τ`` with ``v_z = −v`` until ``z`` reaches ``z_touch + final_height``; from there ``z`` is
    NaN (not controlled) and ``v_z = −final_speed``: the velocity command goes on until the touchdown.
    ``z_touch_m`` is where the body origin rests on the pad (pad top + the gear's resting height).
    """
    z_final = z_touch_m + params.final_height_m
    if z_start_m <= z_final:
        return math.nan, -params.final_speed_m_s
    z = z_start_m - params.speed_m_s * max(tau_s, 0.0)
    if z > z_final:
        return z, -params.speed_m_s
    return math.nan, -params.final_speed_m_s


# --- touchdown -----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TouchdownParams:
    """The companion's touchdown check (the flight controller's land detector decides first)."""

    height_tolerance_m: float = unit("m", 0.15, "|z − z_touch| below this counts as at the touchdown height")
    max_vertical_speed_m_s: float = unit("m/s", 0.08, "|v_z| below this counts as stopped")
    hold_s: float = unit("s", 2.5, "both held this long → touchdown (longer than the flight controller's "
                         "1.65 s land detection: a fallback)")

    def __post_init__(self) -> None:
        check_positive("TouchdownParams", height_tolerance_m=self.height_tolerance_m,
                       max_vertical_speed_m_s=self.max_vertical_speed_m_s)
        check_non_negative("TouchdownParams", hold_s=self.hold_s)


class TouchdownDetector:
    """``update`` returns ``"landed"`` when the flight controller says so, ``"stalled"`` when the companion
    sees the vertical speed ≈ 0 at the touchdown height for ``hold_s`` while descending, else ``""``."""

    def __init__(self, params: TouchdownParams | None = None) -> None:
        self.params = params or TouchdownParams()
        self._held_s = 0.0

    def reset(self) -> None:
        self._held_s = 0.0

    def update(self, dt_s: float, fcu_landed: bool, z_m: float, v_z_m_s: float, z_touch_m: float) -> str:
        """Advance by ``dt_s`` [s] with the flight controller's ``landed`` flag and the estimated height and
        vertical speed [m, m/s]."""
        if fcu_landed:
            return "landed"
        p = self.params
        still = abs(z_m - z_touch_m) < p.height_tolerance_m and abs(v_z_m_s) < p.max_vertical_speed_m_s
        self._held_s = self._held_s + dt_s if still else 0.0
        return "stalled" if still and self._held_s >= p.hold_s else ""
