"""Geometric fast mode of the perception detectors: the messages of ``core.detections`` without rendering.

For long campaigns the simulator can skip the rendered camera + image detector pipeline and compute what the
detectors would report from the ground truth (issue 3; thesis §5.2.5, Table 5.1):

- **markers** (ArUco/AprilTag, ``VirtualMarkerDetector``) and **QR codes** (``VirtualQrDetector``): the
  true corners of every marker of the world (``sim.virtual_view.square_targets``) are projected through the
  camera model (``core.camera_geometry``, with distortion). A marker is a candidate only if all four corners
  are in front of the camera and inside the image (``edge_margin_px`` from its border), its face is towards
  the camera (n · view < 0) and no geom hides a corner (rays from the optical centre, ``mujoco.mj_multiRay``, the
  vehicle's body excluded: a hit more than ``occlusion_tolerance_m`` before the corner occludes it). It is
  then detected with a probability that ramps from 0 at ``min_side_px`` (shortest projected side) to
  ``p_max`` at ``full_side_px`` and falls with the viewing angle; its corners get the radial bias and
  Gaussian noise measured on rendered frames; the pose is solved from the noisy corners by IPPE-square PnP
  + LM exactly as ``perception.pose`` does, with the covariance of ``core.square_pose``. The rendered
  pipeline's error structure (depth error growing with distance, lateral error from the depth error along
  an oblique ray) thus follows by construction. ``tests/sim/test_virtual_detectors.py`` checks that both
  modes agree on the same poses; ``benchmarks/aruco_table51.py`` reports both against Table 5.1.
- **coloured poles** (§4.2.2, eq. 4.5–4.7) and **taped floor squares** (§4.4.3, Fig. 4.40):
  ``VirtualPoleDetector`` and ``VirtualTapeDetector`` (``sim.virtual_scene``).

Every detector takes an injected ``numpy.random.Generator``: the same seed and poses give the same messages.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from uavgnc.core.detections import MarkerDetection, PoseWithCovariance, QrDetection
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.rotations import rotmat_to_quat
from uavgnc.core.square_pose import covariance_from_projection_jacobian, rms_residual_px, square_object_points
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.virtual_scene import VirtualPoleDetector, VirtualPoleParams, VirtualTapeDetector, VirtualTapeParams
from uavgnc.sim.virtual_view import SquareTarget, VirtualView, square_targets

Array = NDArray[np.float64]

__all__ = ["QR_DEFAULTS", "SquareSighting", "SquareTarget", "VirtualMarkerDetector", "VirtualPoleDetector",
           "VirtualPoleParams", "VirtualQrDetector", "VirtualSquareParams", "VirtualTapeDetector", "VirtualTapeParams",
           "VirtualView", "canonical_dictionary", "solve_square_pnp", "square_targets"]


# --- square targets: markers and QR codes ------------------------------------------------------------------
@dataclass(frozen=True)
class VirtualSquareParams:
    """Detection and corner-error model of square targets (markers, QR codes).

    Defaults: measured on the set-up of Table 5.1 (§5.2.7) rendered by MuJoCo: the 0.19 m ``DICT_4X4_50``
    ArUco seen by the ANT-X's downward OpenMV (Table 2.3 optics, distorted) at QQVGA/QVGA/VGA from 0.5–9 m
    and detected by ``perception.MarkerDetector`` (OpenCV, sub-pixel corners). Detection rate ≈ 0 below a
    10 px shortest side and ≈ 1 above 20 px at every resolution, unless a corner is within 2 px of the image
    border. Corner error = an inward radial bias ``b0 + b1 / s`` (s = max(shortest side, 22 px): −0.27 px up
    to 22 px, −0.12 px at 120 px, the shrink that makes the rendered pipeline overestimate depth by
    0.4–1.2 cm) plus independent Gaussian noise of σ = ``σ0 + σ1 / s`` along the centre-to-corner direction
    (0.27 → 0.21 px) and across it (0.49 → 0.27 px). The viewing-angle limits are assumed (the downward flights
    stay within 20° of the normal). ``covariance_sigma_px`` is the σ the pose covariance assumes, the real
    pipeline's (``perception.markers.DEFAULT_PIXEL_SIGMA_PX["opencv"]``).
    """

    min_side_px: float = unit("px", 10.0, "shortest projected side below which nothing is detected")
    full_side_px: float = unit("px", 20.0, "shortest side from which the detection probability is p_max")
    p_max: float = unit("-", 1.0, "detection probability of a large, frontal target")
    edge_margin_px: float = unit("px", 2.0, "corners must lie this far inside the image border")
    full_angle_rad: float = unit("rad", math.radians(60.0), "viewing angle up to which p is not reduced")
    max_angle_rad: float = unit("rad", math.radians(85.0), "viewing angle from which nothing is detected")
    corner_bias_px: float = unit("px", -0.09, "radial corner bias b0 (negative: inward)")
    corner_bias_side_px2: float = unit("px²", -4.0, "radial corner bias b1, over the shortest side")
    corner_sigma_radial_px: float = unit("px", 0.20, "corner noise σ0 along the centre-to-corner direction")
    corner_sigma_tangential_px: float = unit("px", 0.22, "corner noise σ0 across it")
    corner_sigma_radial_side_px2: float = unit("px²", 1.5, "radial σ1, over the shortest side")
    corner_sigma_tangential_side_px2: float = unit("px²", 6.0, "tangential σ1, over the shortest side")
    saturation_side_px: float = unit("px", 22.0, "sides below this count as this in the 1/side terms")
    covariance_sigma_px: float = unit("px", 0.3, "corner σ the pose covariance assumes")
    occlusion_tolerance_m: float = unit("m", 0.01, "a ray hit this much before a corner occludes it")

    def __post_init__(self) -> None:
        owner = "VirtualSquareParams"
        check_positive(owner, full_side_px=self.full_side_px, max_angle_rad=self.max_angle_rad,
                       covariance_sigma_px=self.covariance_sigma_px, saturation_side_px=self.saturation_side_px)
        check_non_negative(owner, min_side_px=self.min_side_px, edge_margin_px=self.edge_margin_px,
                           full_angle_rad=self.full_angle_rad, corner_sigma_radial_px=self.corner_sigma_radial_px,
                           corner_sigma_tangential_px=self.corner_sigma_tangential_px,
                           corner_sigma_radial_side_px2=self.corner_sigma_radial_side_px2,
                           corner_sigma_tangential_side_px2=self.corner_sigma_tangential_side_px2,
                           occlusion_tolerance_m=self.occlusion_tolerance_m)
        if not 0.0 <= self.p_max <= 1.0:
            raise ValueError(f"{owner}.p_max must be in [0, 1], got {self.p_max!r}")
        if self.full_side_px <= self.min_side_px:
            raise ValueError(f"{owner}.full_side_px must be > min_side_px, got {self.full_side_px!r}")
        if not self.full_angle_rad < self.max_angle_rad <= math.pi / 2:
            raise ValueError(f"{owner}.max_angle_rad must be in (full_angle_rad, pi/2], got {self.max_angle_rad!r}")

    def corner_model(self, side_px: float) -> tuple[float, float, float]:
        """(radial bias, radial σ, tangential σ) [px] of the corners of a target of shortest side ``side_px``:
        ``x0 + x1 / max(side, saturation_side_px)`` each."""
        inv = 1.0 / max(side_px, self.saturation_side_px)
        return (self.corner_bias_px + self.corner_bias_side_px2 * inv,
                self.corner_sigma_radial_px + self.corner_sigma_radial_side_px2 * inv,
                self.corner_sigma_tangential_px + self.corner_sigma_tangential_side_px2 * inv)

    def corner_model_arrays(self, side_px: Array) -> tuple[Array, Array, Array]:
        """``corner_model`` of an array of shortest sides [px], element by element (the same arithmetic)."""
        inv = 1.0 / np.maximum(side_px, self.saturation_side_px)
        return (self.corner_bias_px + self.corner_bias_side_px2 * inv,
                self.corner_sigma_radial_px + self.corner_sigma_radial_side_px2 * inv,
                self.corner_sigma_tangential_px + self.corner_sigma_tangential_side_px2 * inv)

    def probabilities(self, side_px: Array, angle_rad: Array) -> Array:
        """``probability`` of arrays of sides [px] and angles [rad], element by element (the same arithmetic)."""
        p_side = (side_px - self.min_side_px) / (self.full_side_px - self.min_side_px)
        p_angle = (self.max_angle_rad - angle_rad) / (self.max_angle_rad - self.full_angle_rad)
        return self.p_max * (np.clip(p_side, 0.0, 1.0) * np.clip(p_angle, 0.0, 1.0))

    def probability(self, side_px: float, angle_rad: float) -> float:
        """Detection probability of a target with shortest side ``side_px`` seen at ``angle_rad`` off its
        normal: ``p_max`` × a linear ramp in side × a linear ramp in angle."""
        p_side = (side_px - self.min_side_px) / (self.full_side_px - self.min_side_px)
        p_angle = (self.max_angle_rad - angle_rad) / (self.max_angle_rad - self.full_angle_rad)
        return self.p_max * float(np.clip(p_side, 0.0, 1.0) * np.clip(p_angle, 0.0, 1.0))


#: QR codes (21+ modules) need more pixels than 6-module markers. Measured on rendered 0.5 m LDC 2020 codes
#: (OpenMV down camera, QQVGA–VGA, ``perception.QrDetector``): none decoded below a 35 px side, all from
#: ~62 px; corners biased 0.25 px inward with σ ≈ 0.6–1.1 px radial (growing with size) and 0.4–0.7 px
#: tangential (mid values taken). The angle limits are assumed; σ for the covariance is ``QrDetectorParams``'.
QR_DEFAULTS = VirtualSquareParams(min_side_px=35.0, full_side_px=62.0, corner_bias_px=-0.25, corner_bias_side_px2=0.0,
                                  corner_sigma_radial_px=0.85, corner_sigma_tangential_px=0.55,
                                  corner_sigma_radial_side_px2=0.0, corner_sigma_tangential_side_px2=0.0,
                                  covariance_sigma_px=0.5, full_angle_rad=math.radians(45.0),
                                  max_angle_rad=math.radians(70.0))


def initial_square_pose(obj: Array, img: Array, K: Array, D: Array) -> tuple[Array, Array]:
    """Best IPPE-square solution (rvec, tvec); OpenCV's IPPE returns NaN for an exactly fronto-parallel
    square, where the iterative solver (started from the homography) is used instead."""
    n, rvecs, tvecs, _ = cv2.solvePnPGeneric(obj, img, K, D, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    for r, t in zip(rvecs, tvecs, strict=True):
        if np.all(np.isfinite(r)) and np.all(np.isfinite(t)):
            return r.copy(), t.copy()
    ok, r, t = cv2.solvePnP(obj, img, K, D, flags=cv2.SOLVEPNP_ITERATIVE)
    if n == 0 and not ok:
        raise ValueError("PnP found no pose for these corners")
    return r, t


def solve_square_pnp(corners_px: Array, size_m: float, K: Array, D: Array,
                     covariance_sigma_px: float) -> tuple[PoseWithCovariance, float]:
    """``T_CO`` of a square of side ``size_m`` [m] from corners (4 × 2) [px, tl tr br bl] by IPPE-square +
    LM (``initial_square_pose``), as ``perception.pose.solve_square_pose``, with the covariance of
    ``core.square_pose``; and the RMS reprojection error [px]."""
    obj = square_object_points(size_m)
    img = np.asarray(corners_px, dtype=float).reshape(4, 1, 2)
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, D, *initial_square_pose(obj, img, K, D))
    projected, J = cv2.projectPoints(obj, rvec, tvec, K, D)
    R, _ = cv2.Rodrigues(rvec)
    cov = covariance_from_projection_jacobian(J, rvec, covariance_sigma_px)
    return PoseWithCovariance(tvec.ravel(), rotmat_to_quat(R), cov), rms_residual_px(projected, img)


@dataclass(frozen=True)
class SquareSighting:
    """One simulated sighting: the target, its true and noisy corners [px], the shortest side [px], the
    viewing angle [rad] and the detection probability."""

    target: SquareTarget
    true_corners_px: Array
    corners_px: Array
    side_px: float
    angle_rad: float
    probability: float


#: corner i's successor around the square (``np.roll(corners, -1, axis=0)``)
_NEXT_CORNER = np.array([1, 2, 3, 0])


def _row_dots(a: Array, b: Array) -> Array:
    """Dot products of matching rows (n × 3 each), each by the same BLAS dot as ``a[i] @ b[i]``
    (``np.linalg.norm(x)`` is ``sqrt(x @ x)``): a stacked 1 × 3 @ 3 × 1 matmul."""
    return (a[:, None, :] @ b[:, :, None])[:, 0, 0]


def _diagonal_intersections(corners: Array) -> Array:
    """``core.detections.diagonal_intersection`` of k quadrilaterals (k × 4 × 2) at once [px], bit for bit (the
    2 × 2 determinants and solves are the same LAPACK calls per quadrilateral, stacked)."""
    c = corners
    d1, d2 = c[:, 2] - c[:, 0], c[:, 3] - c[:, 1]
    A = np.empty((len(c), 2, 2))
    A[:, :, 0], A[:, :, 1] = d1, -d2
    ok = np.abs(np.linalg.det(A)) >= 1e-12
    if ok.all():
        return c[:, 0] + np.linalg.solve(A, (c[:, 1] - c[:, 0])[:, :, None])[:, 0] * d1
    out = np.add.reduce(c, axis=1) / 4.0  # degenerate: the corners' mean
    if ok.any():
        s = np.linalg.solve(A[ok], (c[ok, 1] - c[ok, 0])[:, :, None])[:, 0]
        out[ok] = c[ok, 0] + s * d1[ok]
    return out


class _VirtualSquares:
    """Shared engine of the marker and QR fast modes (see the module docstring)."""

    kind = ""

    def __init__(self, view: VirtualView, arena: ArenaSpec, rng: np.random.Generator,
                 params: VirtualSquareParams, targets: Sequence[SquareTarget] | None = None) -> None:
        self.view, self.arena, self.rng, self.params = view, arena, rng, params
        every = square_targets(view.model, arena) if targets is None else targets
        self.targets = tuple(t for t in every if t.kind == self.kind)
        self._geom_ids = np.array([t.geom_id for t in self.targets], dtype=int)
        self._corners_local = np.array([t.corners_local for t in self.targets], dtype=float).reshape(-1, 4, 3)
        # a target's angular radius bound: its corners lie within this distance of its geom centre [m]
        self._radii = np.array([float(np.max(np.linalg.norm(t.corners_local, axis=1))) for t in self.targets])
        self._half_fov_rad = view.half_field_of_view_rad

    def _in_field_of_view(self, p_MC: Array, R_MC: Array) -> NDArray[np.bool_]:
        """Targets that may project into the image: the angle between the optical axis and the ray to the
        target's centre is at most the half field of view plus the target's angular radius (and a margin).
        The others would fail the image test of ``sightings`` anyway (no random draw is skipped)."""
        if not len(self.targets):
            return np.zeros(0, dtype=bool)
        v = self.view.data.geom_xpos[self._geom_ids] - p_MC
        d = np.sqrt(np.add.reduce(v * v, axis=1))
        d_min = np.maximum(d, 1e-9)
        angle = np.arccos(np.minimum(np.maximum((v @ R_MC[:, 2]) / d_min, -1.0), 1.0))
        spread = np.arcsin(np.minimum(self._radii / d_min, 1.0))  # radii / d >= 0
        return (d <= self._radii) | (angle <= self._half_fov_rad + spread + 0.05)

    def sightings(self) -> list[SquareSighting]:
        """Targets that pass the geometric tests now (drawing corner noise; not yet the detection draw).

        All candidates of the frame are tested together (stacked corners, one projection, one
        ``mj_multiRay`` for the occlusion rays). Every product is arranged to round exactly as a per-target
        loop does (stacked matmuls doing each target's small BLAS product, element-wise arithmetic
        otherwise), so the results are bit-identical to it; ``tests/sim/_reference_squares.py`` keeps that
        loop and ``tests/sim/test_virtual_squares_equivalence.py`` compares the two."""
        v, p = self.view, self.params
        v.update()
        p_MC, R_MC = v.pose_in_map()
        idx = self._in_field_of_view(p_MC, R_MC).nonzero()[0]
        if not len(idx):
            return []
        gids = self._geom_ids[idx]
        R_MG = v.data.geom_xmat[gids].reshape(-1, 3, 3)
        corners_M = v.data.geom_xpos[gids][:, None, :] + self._corners_local[idx] @ R_MG.transpose(0, 2, 1)
        to_cam = p_MC - np.add.reduce(corners_M, axis=1) / 4.0  # the corners' mean
        cos_angle = _row_dots(R_MG[:, :, 2], to_cam) / np.sqrt(_row_dots(to_cam, to_cam))
        keep = (cos_angle > 0.0).nonzero()[0]  # seen from behind (n · view >= 0): dropped
        if not len(keep):
            return []
        idx, corners_M, cos_angle = idx[keep], corners_M[keep], cos_angle[keep]
        uv, inside = v.project_sets(corners_M, p_MC, R_MC, p.edge_margin_px)  # in the image, off its border
        keep = inside.all(axis=1).nonzero()[0]
        if not len(keep):
            return []
        idx, corners_M, cos_angle, uv = idx[keep], corners_M[keep], cos_angle[keep], uv[keep]
        step = uv - uv[:, _NEXT_CORNER]
        side = np.sqrt(np.add.reduce(step * step, axis=2)).min(axis=1)
        angle = np.array([math.acos(min(1.0, c)) for c in cos_angle.tolist()])
        prob = p.probabilities(side, angle)
        keep = (~(prob <= 0.0)).nonzero()[0]  # as the loop's `prob <= 0.0: skip` (NaN would stay)
        if not len(keep):
            return []
        seen = v.visible(corners_M[keep], p_MC, p.occlusion_tolerance_m).reshape(-1, 4).all(axis=1)
        keep = keep[seen]
        if not len(keep):
            return []
        idx, uv, side, angle, prob = idx[keep], uv[keep], side[keep], angle[keep], prob[keep]
        noisy = self._noisy(uv, side)
        return [SquareSighting(self.targets[i], uv[k], noisy[k], s, a, q) for k, (i, s, a, q)
                in enumerate(zip(idx.tolist(), side.tolist(), angle.tolist(), prob.tolist(), strict=True))]

    def _noisy(self, uv: Array, side: Array) -> Array:
        """Noisy corners (k × 4 × 2) [px] of k targets' true ones (k × 4 × 2), shortest sides ``side`` (k,):
        the draws of each target in turn (``standard_normal((2, 4))`` each, one call for all)."""
        p = self.params
        radial = uv - _diagonal_intersections(uv)[:, None, :]
        radial /= np.sqrt(np.add.reduce(radial * radial, axis=2))[:, :, None]
        tangential = np.empty_like(radial)
        tangential[:, :, 0], tangential[:, :, 1] = -radial[:, :, 1], radial[:, :, 0]
        n = self.rng.standard_normal((len(uv), 2, 4))
        bias, s_r, s_t = p.corner_model_arrays(side)
        return uv + (bias[:, None] + s_r[:, None] * n[:, 0])[:, :, None] * radial + \
            (s_t[:, None] * n[:, 1])[:, :, None] * tangential

    def _detected(self) -> list[SquareSighting]:
        return [s for s in self.sightings() if self.rng.random() < s.probability]

    def _pose(self, s: SquareSighting, key: int | str, sizes: float | Mapping[Any, float] | None,
              with_pose: bool) -> tuple[PoseWithCovariance | None, float, float]:
        """(pose, RMS reprojection error [px], size [m]) with the size the companion assumes: one for all,
        one per id/text (missing: no pose), or None for the true one."""
        size = s.target.size_m if sizes is None else sizes.get(key) if isinstance(sizes, Mapping) else sizes
        if size is None or not with_pose:
            return None, math.nan, math.nan
        pose, rms = solve_square_pnp(s.corners_px, float(size), self.view.K, self.view.D,
                                     self.params.covariance_sigma_px)
        return pose, rms, float(size)


@functools.lru_cache(maxsize=32)
def canonical_dictionary(name: str) -> str:
    """OpenCV's spelling of a dictionary name given with or without ``DICT_`` in any case (as
    ``perception.resolve_dictionary``: ``DICT_APRILTAG_36h11``, not ``…36H11``)."""
    key = name.strip().upper()
    key = key if key.startswith("DICT_") else "DICT_" + key
    found = sorted((n for n in dir(cv2.aruco) if n.startswith("DICT_") and n.upper() == key), key=str.isupper)
    if not found:
        raise ValueError(f"unknown marker dictionary {name!r}")
    return found[0]


class VirtualMarkerDetector(_VirtualSquares):
    """Fast mode of ``perception.MarkerDetector``: ``MarkerDetection`` messages of the world's ArUco /
    AprilTag markers (dictionary ``arena.aruco_dictionary``) seen by ``view``.

    Args:
        view: the camera.
        arena: the world (its markers and dictionary).
        rng: draws the corner noise and the detections.
        params: detection and error model (default: calibrated on rendered frames, Table 5.1 set-up).
        targets: the markers (default ``square_targets(view.model, arena)``).
    """

    kind = "aruco"

    def __init__(self, view: VirtualView, arena: ArenaSpec, rng: np.random.Generator,
                 params: VirtualSquareParams | None = None, targets: Sequence[SquareTarget] | None = None) -> None:
        super().__init__(view, arena, rng, params or VirtualSquareParams(), targets)
        self.dictionary = canonical_dictionary(arena.aruco_dictionary)

    def detect(self, t_us: int, marker_size_m: float | Mapping[int, float] | None = None, *, with_pose: bool = True,
               frame_id: str | None = None) -> list[MarkerDetection]:
        """Detections at capture time ``t_us`` [µs], sorted by id then position like the real detector.

        ``marker_size_m``: the side [m] the companion assumes (one, or per id); None takes the true sizes.
        ``with_pose=False`` gives corners only (the real detector without intrinsics).
        """
        out = []
        for s in self._detected():
            mid = int(s.target.payload)
            pose, rms, size = self._pose(s, mid, marker_size_m, with_pose)
            out.append(MarkerDetection(t_us=t_us, marker_id=mid, corners=s.corners_px, dictionary=self.dictionary,
                                       frame_id=frame_id or self.view.spec.frame_id, pose=pose, marker_size_m=size,
                                       pixel_sigma_px=self.params.covariance_sigma_px, reprojection_error_px=rms))
        out.sort(key=lambda d: (d.marker_id, float(d.corners[0, 1]), float(d.corners[0, 0])))
        return out


class VirtualQrDetector(_VirtualSquares):
    """Fast mode of ``perception.QrDetector``: decoded ``QrDetection`` messages of the world's QR pads
    (§4.2: 0.5 m codes on 1 × 1 m blue pads), sorted by text. Arguments as ``VirtualMarkerDetector``;
    default model ``QR_DEFAULTS``."""

    kind = "qr"

    def __init__(self, view: VirtualView, arena: ArenaSpec, rng: np.random.Generator,
                 params: VirtualSquareParams | None = None, targets: Sequence[SquareTarget] | None = None) -> None:
        super().__init__(view, arena, rng, params or QR_DEFAULTS, targets)

    def detect(self, t_us: int, code_size_m: float | Mapping[str, float] | None = None, *, with_pose: bool = True,
               frame_id: str | None = None) -> list[QrDetection]:
        """Decoded codes at ``t_us`` [µs]; ``code_size_m`` as ``marker_size_m`` of the marker detector."""
        out = []
        for s in self._detected():
            text = s.target.payload
            pose, rms, size = self._pose(s, text, code_size_m, with_pose)
            out.append(QrDetection(t_us=t_us, text=text, corners=s.corners_px,
                                   frame_id=frame_id or self.view.spec.frame_id, pose=pose, size_m=size,
                                   pixel_sigma_px=self.params.covariance_sigma_px, reprojection_error_px=rms))
        out.sort(key=lambda d: d.text)
        return out
