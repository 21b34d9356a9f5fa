"""What a camera of the simulator's geometric fast mode sees, without rendering (``sim.virtual_detectors``).

``square_targets`` locates every square marker of a world (pads, robot tops, wall sheets, the carrier's
plate) on the very textures MuJoCo draws (``sim.world_content.marker_textures``): the dark symbol's edges in
texels, mapped onto the textured +z face of its geom (a texture's row 0 lies at the face's +y edge, seen
from outside), so the corners agree with the rendered images to a fraction of a texel. ``VirtualView`` holds
one camera: its optics (``CameraSpec``: K, distortion of App. B), its ground-truth pose from the carrying
body and the spec's mounting, projection with a field-of-view guard (a strongly distorted lens folds
points from outside the image back into it), and occlusion tests by ray casts from the optical centre
(one ``mujoco.mj_multiRay`` a query), excluding the carrying body. ``project_sets`` is the
batched projection used per camera frame by the square-target detectors, with the results of ``project``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np
from numpy.typing import NDArray

from uavgnc.core.camera_geometry import project, undistort_normalized
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.camera_specs import CameraSpec
from uavgnc.sim.markers import aruco_dictionary, parse_marker
from uavgnc.sim.mjcf import VEHICLE_PREFIX
from uavgnc.sim.world_content import marker_textures

Array = NDArray[np.float64]
_DARK = 128  # grey level below which a texel is part of a marker symbol
_POINTWISE_MAX = 48  # VirtualView._image: up to this many points one by one in Python floats, more in numpy


# --- world targets ---------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class SquareTarget:
    """A square marker of the world: ``kind`` ``aruco`` or ``qr``, ``payload`` its id (digits) or text,
    ``size_m`` its sized side [m] (``sim.markers``), drawn on geom ``geom_id`` whose frame holds its corners
    ``corners_local`` (4 × 3, tl tr br bl, on the geom's +z face) [m]; ``modules`` across that side."""

    kind: str
    payload: str
    size_m: float
    geom_id: int
    corners_local: Array
    modules: int


def _symbol_rect(image: NDArray[np.uint8], centre_px: tuple[float, float], side_px: float) -> Array:
    """(x0, y0, x1, y1) [texels, edges] of the dark symbol nearest to its nominal place in a texture."""
    grey = image.min(axis=2) if image.ndim == 3 else image
    h, w = grey.shape
    r = 0.5 * side_px + 3.0
    x0, x1 = max(0, math.floor(centre_px[0] - r)), min(w, math.ceil(centre_px[0] + r))
    y0, y1 = max(0, math.floor(centre_px[1] - r)), min(h, math.ceil(centre_px[1] + r))
    dark = grey[y0:y1, x0:x1] < _DARK
    rows, cols = np.flatnonzero(dark.any(axis=1)), np.flatnonzero(dark.any(axis=0))
    return np.array([x0 + cols[0], y0 + rows[0], x0 + cols[-1] + 1, y0 + rows[-1] + 1], dtype=float)


def _modules(marker: str, dictionary: str) -> int:
    kind, payload = parse_marker(marker)
    if kind == "aruco":
        return int(aruco_dictionary(dictionary).markerSize) + 2
    qr = cv2.QRCodeEncoder.create().encode(payload)
    dark = np.argwhere(qr < _DARK)
    return int(dark[:, 0].max() - dark[:, 0].min() + 1)


def square_targets(model: mujoco.MjModel, arena: ArenaSpec) -> tuple[SquareTarget, ...]:
    """Every marker of ``arena`` in ``model`` (built from it by ``sim.mjcf``), located on its texture."""
    textures = marker_textures(arena)
    items: list[tuple[str, str, str, float, float]] = []  # geom, texture, marker, size, label shift
    for p in arena.pads:
        if p.marker:
            items.append((f"pad:{p.name}", f"pad:{p.name}", p.marker, p.marker_size_m or 0.5 * p.size, 0.0))
    for rb in arena.robots:
        items.append((f"robot:{rb.name}:top", f"robot:{rb.name}", rb.marker, rb.marker_size_m, 0.1 if rb.label else 0))
    for wm in arena.wall_markers:
        items.append((f"wallmarker:{wm.name}", f"wallmarker:{wm.name}", wm.marker, wm.marker_size_m, 0.0))
    if arena.carrier is not None:
        items.append(("carrier:marker", "carrier:marker", arena.carrier.marker, arena.carrier.marker_size_m, 0.0))
    out = []
    for geom, tex, marker, size, shift in items:
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, geom)
        if gid < 0:
            raise ValueError(f"the model has no geom {geom!r}: build it from the same arena")
        image = textures[tex]
        h, w = image.shape[:2]
        hx, hy, hz = (float(s) for s in model.geom_size[gid])
        side = size * w / (2 * hx)
        x0, y0, x1, y1 = _symbol_rect(image, (w / 2, h / 2 - shift * h), side)
        xl, xr = (-0.5 + x0 / w) * 2 * hx, (-0.5 + x1 / w) * 2 * hx
        yt, yb = (0.5 - y0 / h) * 2 * hy, (0.5 - y1 / h) * 2 * hy
        corners = np.array([[xl, yt, hz], [xr, yt, hz], [xr, yb, hz], [xl, yb, hz]])
        kind, payload = parse_marker(marker)
        out.append(SquareTarget(kind, payload, size, gid, corners, _modules(marker, arena.aruco_dictionary)))
    return tuple(out)


# --- the camera ------------------------------------------------------------------------------------------
class VirtualView:
    """One camera of the fast mode: the optics of ``spec``, its ground-truth pose and occlusion ray casts.

    Args:
        model, data: the world (``SimEngine.model``/``.data``).
        spec: the camera (intrinsics, distortion, mounting on the vehicle body).
        body: the body carrying the camera and excluded from the ray casts (default the vehicle ``uav``).
        sync_kinematics: recompute positions (``mj_kinematics``) before each query, as ``CameraRenderer``
            does, so actors moved since the last physics step are where they are.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, spec: CameraSpec, *, body: str = VEHICLE_PREFIX,
                 sync_kinematics: bool = True) -> None:
        self.model, self.data, self.spec = model, data, spec
        self.body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if self.body_id < 0:
            raise ValueError(f"the model has no body {body!r}")
        self.sync_kinematics = sync_kinematics
        self.K, self.D = spec.K, np.array(spec.distortion)
        self.width, self.height = spec.width_px, spec.height_px
        W, H = self.width, self.height
        border = np.array([[-0.5, -0.5], [W - 0.5, -0.5], [W - 0.5, H - 0.5], [-0.5, H - 0.5],
                           [(W - 1) / 2, -0.5], [(W - 1) / 2, H - 0.5], [-0.5, (H - 1) / 2], [W - 0.5, (H - 1) / 2]])
        xy = undistort_normalized((border - self.K[:2, 2]) / np.diag(self.K)[:2], self.D)
        self._max_r2 = 1.05 * float(np.max(np.sum(xy**2, axis=1)))  # beyond: distortion may fold points back
        #: angle between the optical axis and the most oblique ray that reaches the image (border, + 5 %) [rad]
        self.half_field_of_view_rad = math.atan(math.sqrt(self._max_r2))
        self._geomid = np.zeros(1, dtype=np.int32)
        self._R_BC, self._p_BC = spec.R_BC, np.asarray(spec.position_m, dtype=float)  # the mounting, once
        # the optics as floats for the point-by-point path of ``_image``: (f_u, f_v, u0, v0), (k1, k2, p1, p2, k3)
        self._k = (float(self.K[0, 0]), float(self.K[1, 1]), float(self.K[0, 2]), float(self.K[1, 2]))
        self._d = tuple(float(c) for c in self.D)  # CameraSpec checks there are five

    def update(self) -> None:
        """Bring positions up to date (if ``sync_kinematics``)."""
        if self.sync_kinematics:
            mujoco.mj_kinematics(self.model, self.data)

    def pose_in_map(self) -> tuple[Array, Array]:
        """Ground truth (p_MC [m], R_MC) of the optical frame at the last kinematics update."""
        R_MB = np.asarray(self.data.xmat[self.body_id]).reshape(3, 3)
        p = np.asarray(self.data.xpos[self.body_id]) + R_MB @ self._p_BC
        return p, R_MB @ self._R_BC

    def project(self, points_M: Array, p_MC: Array, R_MC: Array) -> tuple[Array, NDArray[np.bool_]]:
        """Pixels (n × 2) of map points and whether each is in front of the lens, inside its field of view
        and inside the image."""
        return self._image((np.asarray(points_M, dtype=float).reshape(-1, 3) - p_MC) @ R_MC)

    def project_sets(self, points_M: Array, p_MC: Array, R_MC: Array, margin_px: float = 0.0
                     ) -> tuple[Array, NDArray[np.bool_]]:
        """``project`` of n sets of k map points (n × k × 3) at once: pixels (n × k × 2) and the flags (n × k),
        bit for bit those of ``project`` on each set (the frame change is one stacked matmul doing the same
        k × 3 @ 3 × 3 product per set; the rest is element-wise). ``margin_px`` [px, >= 0]: the flags also
        require the pixel to lie this far inside the image border (u in [m − 0.5, W − 0.5 − m], v alike)."""
        pts = np.asarray(points_M, dtype=float)
        uv, inside = self._image(((pts - p_MC) @ R_MC).reshape(-1, 3), margin_px)
        return uv.reshape(*pts.shape[:-1], 2), inside.reshape(pts.shape[:-1])

    def _image(self, pc: Array, margin_px: float = 0.0) -> tuple[Array, NDArray[np.bool_]]:
        """Pixels and in-image flags (``margin_px`` inside the border) of points (n × 3) in the optical frame.

        Up to ``_POINTWISE_MAX`` points go through ``_image_pointwise`` (Python floats: a numpy call costs more
        than a point's whole arithmetic), more through numpy; both do eq. B.16–B.25 as
        ``core.camera_geometry.project`` does, operation by operation, so the results are the same bits."""
        if len(pc) <= _POINTWISE_MAX:
            return self._image_pointwise(pc, margin_px)
        front = pc[:, 2] > 1e-6
        z = np.where(front, pc[:, 2], 1.0)
        r2 = (pc[:, 0] ** 2 + pc[:, 1] ** 2) / z**2
        uv = project(self.K, self.D, np.column_stack((pc[:, :2], z)))
        m = margin_px
        inside = (front & (r2 <= self._max_r2) & (uv[:, 0] >= m - 0.5) & (uv[:, 0] <= self.width - 0.5 - m)
                  & (uv[:, 1] >= m - 0.5) & (uv[:, 1] <= self.height - 0.5 - m))
        return uv, inside

    def _image_pointwise(self, pc: Array, margin_px: float) -> tuple[Array, NDArray[np.bool_]]:
        """``_image`` point by point in Python floats (IEEE double, one rounding per operation as numpy's
        element-wise ufuncs, in the order of ``core.camera_geometry.distort_normalized`` and ``project``)."""
        fu, fv, u0, v0 = self._k
        k1, k2, p1, p2, k3 = self._d
        tp1, tp2 = 2.0 * p1, 2.0 * p2
        lo, hi_u, hi_v = margin_px - 0.5, self.width - 0.5 - margin_px, self.height - 0.5 - margin_px
        max_r2 = self._max_r2
        uv, inside = [], []
        for X, Y, Z in pc.tolist():
            front = Z > 1e-6
            z = Z if front else 1.0
            r2_guard = (X * X + Y * Y) / (z * z)
            x, y = X / z, Y / z
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            xd = x * radial + tp1 * x * y + p2 * (r2 + 2.0 * x * x)
            yd = y * radial + p1 * (r2 + 2.0 * y * y) + tp2 * x * y
            u, v = fu * xd + u0, fv * yd + v0
            uv.append((u, v))
            inside.append(front and r2_guard <= max_r2 and lo <= u <= hi_u and lo <= v <= hi_v)
        return np.array(uv, dtype=float).reshape(-1, 2), np.array(inside, dtype=bool)

    def visible(self, points_M: Array, p_MC: Array, tolerance_m: float) -> NDArray[np.bool_]:
        """Whether the straight lines from the optical centre to the points are free of geoms (vehicle body
        excluded) up to ``tolerance_m`` before each point. Every ray is cast by one ``mujoco.mj_multiRay``: the
        unit directions of one ``mj_ray`` per point (the row norms by the same BLAS dot as ``np.linalg.norm``) and
        the same per-geom intersection routines (its bounding-angle culling only skips geoms a ray misses), so
        the same flags; ``tests/sim/test_virtual_squares_equivalence.py`` checks them against that loop."""
        pts = np.asarray(points_M, dtype=float).reshape(-1, 3)
        pnt = np.ascontiguousarray(p_MC, dtype=float)
        v = pts - pnt
        dist = np.sqrt((v[:, None, :] @ v[:, :, None])[:, 0, 0])
        near = dist <= tolerance_m  # no ray: visible
        if near.any():
            cast = np.flatnonzero(~near)
            if len(cast):
                near[cast] = self._free(pnt, v[cast], dist[cast], tolerance_m)
            return near
        return self._free(pnt, v, dist, tolerance_m)

    def _free(self, pnt: Array, v: Array, dist: Array, tolerance_m: float) -> NDArray[np.bool_]:
        """Whether the rays from ``pnt`` along ``v`` (n × 3, lengths ``dist``) are free up to the tolerance."""
        n = len(v)
        hit, geom = np.empty(n), np.empty(n, dtype=np.int32)
        mujoco.mj_multiRay(self.model, self.data, pnt, (v / dist[:, None]).reshape(-1), None, True, self.body_id,
                           geom, hit, None, n, mujoco.mjMAXVAL)
        return (hit < 0) | (hit >= dist - tolerance_m)

    def first_geoms(self, points_M: Array, p_MC: Array) -> NDArray[np.int32]:
        """Id of the first geom (vehicle body excluded) on the ray from the optical centre towards each point
        (−1: none)."""
        pts = np.asarray(points_M, dtype=float).reshape(-1, 3)
        pnt = np.ascontiguousarray(p_MC, dtype=float)
        out = np.full(len(pts), -1, dtype=np.int32)
        for i, q in enumerate(pts):
            v = q - pnt
            if mujoco.mj_ray(self.model, self.data, pnt, v / np.linalg.norm(v), None, 1, self.body_id,
                             self._geomid) >= 0:
                out[i] = self._geomid[0]
        return out


