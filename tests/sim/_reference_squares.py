"""The per-target formulation of the square-target fast mode, as ``sim.virtual_detectors._VirtualSquares.sightings``
was before it was batched (commit 825c725): one Python iteration per marker / QR code, ``VirtualView.project``
and ``VirtualView.visible`` (one ``mujoco.mj_ray`` per corner) as they were then, copied here so that the
reference does not move with the code under test. ``test_virtual_squares_equivalence.py`` checks the batched
code against it bit for bit.

``ReferenceMarkerDetector`` / ``ReferenceQrDetector`` are the production detectors with ``sightings`` replaced
by this loop, so their ``detect()`` (detection draws, PnP) runs the old pipeline end to end.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from uavgnc.core.camera_geometry import project
from uavgnc.core.detections import diagonal_intersection
from uavgnc.sim.virtual_detectors import SquareSighting, VirtualMarkerDetector, VirtualQrDetector


def reference_project(view, points_M, p_MC, R_MC):
    pc = (np.asarray(points_M, dtype=float).reshape(-1, 3) - p_MC) @ R_MC
    front = pc[:, 2] > 1e-6
    z = np.where(front, pc[:, 2], 1.0)
    r2 = (pc[:, 0] ** 2 + pc[:, 1] ** 2) / z**2
    uv = project(view.K, view.D, np.column_stack((pc[:, :2], z)))
    inside = (front & (r2 <= view._max_r2) & (uv[:, 0] >= -0.5) & (uv[:, 0] <= view.width - 0.5)
              & (uv[:, 1] >= -0.5) & (uv[:, 1] <= view.height - 0.5))
    return uv, inside


def reference_visible(view, points_M, p_MC, tolerance_m):
    pts = np.asarray(points_M, dtype=float).reshape(-1, 3)
    out = np.zeros(len(pts), dtype=bool)
    pnt = np.ascontiguousarray(p_MC, dtype=float)
    geomid = np.zeros(1, dtype=np.int32)
    for i, q in enumerate(pts):
        v = q - pnt
        dist = float(np.linalg.norm(v))
        if dist <= tolerance_m:
            out[i] = True
            continue
        hit = mujoco.mj_ray(view.model, view.data, pnt, v / dist, None, 1, view.body_id, geomid)
        out[i] = hit < 0 or hit >= dist - tolerance_m
    return out


def _in_field_of_view(det, p_MC, R_MC):
    if not len(det.targets):
        return np.zeros(0, dtype=bool)
    geom_ids = np.array([t.geom_id for t in det.targets], dtype=int)
    radii = np.array([float(np.max(np.linalg.norm(t.corners_local, axis=1))) for t in det.targets])
    v = np.asarray(det.view.data.geom_xpos[geom_ids]) - p_MC
    d = np.linalg.norm(v, axis=1)
    angle = np.arccos(np.clip((v @ R_MC[:, 2]) / np.maximum(d, 1e-9), -1.0, 1.0))
    spread = np.arcsin(np.clip(radii / np.maximum(d, 1e-9), 0.0, 1.0))
    return (d <= radii) | (angle <= det.view.half_field_of_view_rad + spread + 0.05)


def _noisy(det, uv, side):
    p = det.params
    radial = uv - diagonal_intersection(uv)
    radial /= np.linalg.norm(radial, axis=1, keepdims=True)
    tangential = np.column_stack((-radial[:, 1], radial[:, 0]))
    n = det.rng.standard_normal((2, 4))
    bias, s_r, s_t = p.corner_model(side)
    return uv + (bias + s_r * n[0])[:, None] * radial + (s_t * n[1])[:, None] * tangential


def reference_sightings(det, reasons: list[tuple[str, str]] | None = None) -> list[SquareSighting]:
    """The per-target loop on detector ``det`` (its view, params, targets and RNG). ``reasons`` (if given)
    collects (payload, why) of each candidate dropped: ``behind``, ``image``, ``probability``, ``occluded``."""
    v, p = det.view, det.params
    v.update()
    p_MC, R_MC = v.pose_in_map()
    out = []

    def drop(t, why):
        if reasons is not None:
            reasons.append((t.payload, why))

    for t, may_see in zip(det.targets, _in_field_of_view(det, p_MC, R_MC), strict=True):
        if not may_see:
            continue
        R_MG = np.asarray(v.data.geom_xmat[t.geom_id]).reshape(3, 3)
        corners_M = np.asarray(v.data.geom_xpos[t.geom_id]) + t.corners_local @ R_MG.T
        to_cam = p_MC - corners_M.mean(axis=0)
        cos_angle = float(R_MG[:, 2] @ to_cam) / float(np.linalg.norm(to_cam))
        if cos_angle <= 0.0:
            drop(t, "behind")
            continue
        uv, inside = reference_project(v, corners_M, p_MC, R_MC)
        m = p.edge_margin_px
        if not inside.all() or uv[:, 0].min() < m - 0.5 or uv[:, 1].min() < m - 0.5 or \
                uv[:, 0].max() > v.width - 0.5 - m or uv[:, 1].max() > v.height - 0.5 - m:
            drop(t, "image")
            continue
        side = float(np.min(np.linalg.norm(uv - np.roll(uv, -1, axis=0), axis=1)))
        angle = math.acos(min(1.0, cos_angle))
        prob = p.probability(side, angle)
        if prob <= 0.0:
            drop(t, "probability")
            continue
        if not reference_visible(v, corners_M, p_MC, p.occlusion_tolerance_m).all():
            drop(t, "occluded")
            continue
        out.append(SquareSighting(t, uv, _noisy(det, uv, side), side, angle, prob))
    return out


class ReferenceMarkerDetector(VirtualMarkerDetector):
    """``VirtualMarkerDetector`` on the per-target loop."""

    def sightings(self) -> list[SquareSighting]:
        return reference_sightings(self)


class ReferenceQrDetector(VirtualQrDetector):
    """``VirtualQrDetector`` on the per-target loop."""

    def sightings(self) -> list[SquareSighting]:
        return reference_sightings(self)
