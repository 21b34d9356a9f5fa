"""View planning on a known map: where a depth camera must look from so that every obstacle face is mapped.

The thesis builds its OctoMap from the stereo camera along the mission (§4.3) and names the Receding Horizon
Next-Best-View planner (Bircher et al. 2016, [105]) for exploration (§1.3.5): pick the view that sees the most
of what is not yet known. With the obstacles known beforehand (the LDC 2021/2022 map, ARENAS.md) the gain of
every view can be computed before the flight, so the views are chosen once, as a *set cover*:

1. the obstacles' exposed faces are sampled on a lattice of ``sample_spacing_m`` (``face_samples``: faces on
   the floor, against another box or on the flight-volume bounds are not surfaces — the referee's rule,
   ``nav.mapping.voxel_scores``);
2. a candidate view is a camera pose (position, yaw) of the vehicle; it *sees* a sample when the sample lies
   inside the camera's field of view (shrunk by ``fov_margin_rad`` for the pose error), between the minimum and
   the maximum range, with an incidence angle below ``max_incidence_rad`` (grazing stereo returns are noisy)
   and no box on the line of sight (``visible_samples``; a numba kernel, slab test per box);
3. greedy set cover with lazy gain evaluation (submodular: a view's gain only shrinks as others are taken,
   Minoux's accelerated greedy), until ``coverage_goal`` of the samples that any candidate sees are covered,
   or the gain of the best view falls below ``min_gain`` samples (``plan_views``).

Pure functions on corner boxes ``(x0, y0, z0, x1, y1, z1)`` [m] (``KnownMap.corner_boxes``); the mission
generates the candidates where its planner can fly (``mission.view_tour``).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.params import check_positive, unit

Array = NDArray[np.float64]
Box = tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class ViewCamera:
    """The depth camera a view is taken with, on the vehicle at yaw ψ and level attitude.

    Body frame FLU; the optical axis points along body x rotated down by ``pitch_down_rad``.
    """

    hfov_rad: float = unit("rad", math.radians(90.0), "full horizontal field of view (ZED, Table 2.2)")
    vfov_rad: float = unit("rad", math.radians(60.0), "full vertical field of view (ZED, Table 2.2)")
    pitch_down_rad: float = unit("rad", math.radians(15.0), "optical axis below horizontal")
    position_m: tuple[float, float, float] = unit("m", (0.0, 0.0, 0.0), "camera origin in base_link")
    min_range_m: float = unit("m", 0.5, "closer samples are not counted (stereo minimum depth + margin)")
    max_range_m: float = unit("m", 4.0, "farther samples are not counted (below the map's integration range)")
    max_incidence_rad: float = unit("rad", math.radians(75.0), "largest angle between the ray and the face normal")
    fov_margin_rad: float = unit("rad", math.radians(5.0), "field of view shrunk by this on each side")

    def __post_init__(self) -> None:
        check_positive("ViewCamera", hfov_rad=self.hfov_rad, vfov_rad=self.vfov_rad, max_range_m=self.max_range_m,
                       max_incidence_rad=self.max_incidence_rad)
        if not 0.0 <= self.min_range_m < self.max_range_m:
            raise ValueError(f"ViewCamera needs 0 <= min_range_m < max_range_m, got {self.min_range_m!r}, "
                             f"{self.max_range_m!r}")
        if not 0.0 <= 2 * self.fov_margin_rad < min(self.hfov_rad, self.vfov_rad):
            raise ValueError(f"ViewCamera.fov_margin_rad {self.fov_margin_rad!r} leaves no field of view")


@dataclass(frozen=True)
class ViewPlanParams:
    """How the set cover is built and when it stops."""

    sample_spacing_m: float = unit("m", 0.2, "lattice of the face samples")
    coverage_goal: float = unit("", 0.99, "stop when this share of the coverable samples is covered")
    min_gain: int = unit("samples", 10, "stop when the best remaining view adds fewer samples")
    max_views: int = unit("", 200, "upper bound on the number of views")

    def __post_init__(self) -> None:
        check_positive("ViewPlanParams", sample_spacing_m=self.sample_spacing_m, max_views=self.max_views)
        if not 0.0 < self.coverage_goal <= 1.0:
            raise ValueError(f"ViewPlanParams.coverage_goal must be in (0, 1], got {self.coverage_goal!r}")
        if self.min_gain < 1:
            raise ValueError(f"ViewPlanParams.min_gain must be >= 1, got {self.min_gain!r}")


@dataclass(frozen=True)
class FaceSamples:
    """Points on the exposed obstacle faces: ``points`` ``(n, 3)`` [m], outward unit ``normals`` ``(n, 3)``,
    ``box`` index and ``face`` name (``"+x"``, ``"-y"``, …) of each sample."""

    points: Array
    normals: Array
    box: NDArray[np.int64]
    face: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.points)


def face_samples(boxes: Sequence[Box], lower_m: ArrayLike, upper_m: ArrayLike, spacing_m: float) -> FaceSamples:
    """Sample the exposed faces of ``boxes`` on a lattice of ``spacing_m`` [m] (cell centres of each face).

    A sample is kept when the point just outside it (2 mm along the normal) is inside the open flight volume
    ``(lower_m, upper_m)`` and outside every box: faces on the floor or on the bounds and the parts of faces
    against other boxes are not surfaces (as in ``nav.mapping.voxel_scores``)."""
    lo, hi = np.asarray(lower_m, float), np.asarray(upper_m, float)
    b = np.asarray(boxes, float).reshape(-1, 6)
    pts: list[Array] = []
    nrm: list[Array] = []
    owner: list[NDArray[np.int64]] = []
    names: list[str] = []
    for k, box in enumerate(b):
        blo, bhi = box[:3], box[3:]
        for axis in range(3):
            u, v = (a for a in range(3) if a != axis)
            nu = max(1, round((bhi[u] - blo[u]) / spacing_m))
            nv = max(1, round((bhi[v] - blo[v]) / spacing_m))
            su = blo[u] + (np.arange(nu) + 0.5) * (bhi[u] - blo[u]) / nu
            sv = blo[v] + (np.arange(nv) + 0.5) * (bhi[v] - blo[v]) / nv
            gu, gv = np.meshgrid(su, sv, indexing="ij")
            for sign, plane in ((-1.0, blo[axis]), (1.0, bhi[axis])):
                p = np.zeros((gu.size, 3))
                p[:, u], p[:, v], p[:, axis] = gu.ravel(), gv.ravel(), plane
                n = np.zeros(3)
                n[axis] = sign
                out = p + 2e-3 * n
                keep = np.all((out > lo) & (out < hi), axis=1)
                for other in b:
                    keep &= ~np.all((out > other[:3]) & (out < other[3:]), axis=1)
                if np.any(keep):
                    pts.append(p[keep])
                    nrm.append(np.repeat(n[None], int(keep.sum()), axis=0))
                    owner.append(np.full(int(keep.sum()), k, dtype=np.int64))
                    names.extend([("+" if sign > 0 else "-") + "xyz"[axis]] * int(keep.sum()))
    if not pts:
        return FaceSamples(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, dtype=np.int64), ())
    return FaceSamples(np.vstack(pts), np.vstack(nrm), np.concatenate(owner), tuple(names))


@nb.njit(cache=True)
def _visibility(positions, yaws, points, normals, boxes, mount, pitch, half_h, half_v, r_min, r_max, cos_inc):
    """``out[i, j, s]``: sample ``s`` seen from position ``i`` at yaw ``j`` (see ``visible_samples``)."""
    n_pos, n_yaw, n_s, n_b = positions.shape[0], yaws.shape[0], points.shape[0], boxes.shape[0]
    out = np.zeros((n_pos, n_yaw, n_s), dtype=np.bool_)
    cp, sp = math.cos(pitch), math.sin(pitch)
    th, tv = math.tan(half_h), math.tan(half_v)
    for j in range(n_yaw):
        cy, sy = math.cos(yaws[j]), math.sin(yaws[j])
        for i in range(n_pos):
            cx = positions[i, 0] + cy * mount[0] - sy * mount[1]
            cyy = positions[i, 1] + sy * mount[0] + cy * mount[1]
            cz = positions[i, 2] + mount[2]
            for s in range(n_s):
                dx, dy, dz = points[s, 0] - cx, points[s, 1] - cyy, points[s, 2] - cz
                r = math.sqrt(dx * dx + dy * dy + dz * dz)
                if r < r_min or r > r_max or r < 1e-9:
                    continue
                if -(dx * normals[s, 0] + dy * normals[s, 1] + dz * normals[s, 2]) < cos_inc * r:
                    continue
                # camera axes: forward f = (cy cp, sy cp, -sp), left l = (-sy, cy, 0), up u = (cy sp, sy sp, cp)
                fwd = cp * (cy * dx + sy * dy) - sp * dz
                if fwd <= 0.0:
                    continue
                left = -sy * dx + cy * dy
                up = sp * (cy * dx + sy * dy) + cp * dz
                if abs(left) > th * fwd or abs(up) > tv * fwd:
                    continue
                # line of sight to the point 2 mm outside the face: blocked if it crosses a box
                ex, ey, ez = dx + 2e-3 * normals[s, 0], dy + 2e-3 * normals[s, 1], dz + 2e-3 * normals[s, 2]
                blocked = False
                for k in range(n_b):
                    t0, t1 = 0.0, 1.0
                    for a in range(3):
                        o = cx if a == 0 else (cyy if a == 1 else cz)
                        d = ex if a == 0 else (ey if a == 1 else ez)
                        lo, hi = boxes[k, a], boxes[k, a + 3]
                        if abs(d) < 1e-12:
                            if o <= lo or o >= hi:
                                t0, t1 = 1.0, 0.0
                                break
                        else:
                            ta, tb = (lo - o) / d, (hi - o) / d
                            if ta > tb:
                                ta, tb = tb, ta
                            t0, t1 = max(t0, ta), min(t1, tb)
                            if t0 >= t1:
                                break
                    if t0 < t1:
                        blocked = True
                        break
                out[i, j, s] = not blocked
    return out


def visible_samples(positions_m: ArrayLike, yaws_rad: ArrayLike, samples: FaceSamples, boxes: Sequence[Box],
                    camera: ViewCamera) -> NDArray[np.bool_]:
    """``(n_positions, n_yaws, n_samples)``: which samples the camera sees from the vehicle at each position
    ``(x, y, z)`` [m] (``base_link``) and yaw [rad] (level attitude; the module docstring gives the rule)."""
    pos = np.ascontiguousarray(np.asarray(positions_m, float).reshape(-1, 3))
    yaw = np.ascontiguousarray(np.asarray(yaws_rad, float).reshape(-1))
    b = np.ascontiguousarray(np.asarray(boxes, float).reshape(-1, 6))
    c = camera
    return _visibility(pos, yaw, np.ascontiguousarray(samples.points), np.ascontiguousarray(samples.normals), b,
                       np.asarray(c.position_m, float), c.pitch_down_rad, c.hfov_rad / 2 - c.fov_margin_rad,
                       c.vfov_rad / 2 - c.fov_margin_rad, c.min_range_m, c.max_range_m,
                       math.cos(c.max_incidence_rad))


@dataclass(frozen=True)
class ViewPlan:
    """The chosen views ``(x, y, z, yaw)`` [m, rad] in the order taken (decreasing gain), the samples each
    one adds (``gains``), and the coverage: ``covered`` / ``coverable`` (seen by some candidate) / all."""

    views: Array
    gains: tuple[int, ...]
    covered: NDArray[np.bool_]
    coverable: NDArray[np.bool_]

    @property
    def coverage(self) -> float:
        """Share of the coverable samples that the views cover."""
        n = int(self.coverable.sum())
        return float(self.covered.sum()) / n if n else 1.0

    @property
    def coverable_share(self) -> float:
        """Share of all samples that some candidate view sees (the rest cannot be mapped from the candidates)."""
        return float(self.coverable.mean()) if self.coverable.size else 1.0


def plan_views(positions_m: ArrayLike, yaws_rad: ArrayLike, samples: FaceSamples, boxes: Sequence[Box],
               camera: ViewCamera | None = None, params: ViewPlanParams | None = None,
               already_seen: NDArray[np.bool_] | None = None) -> ViewPlan:
    """Greedy set cover of ``samples`` by the candidate views ``positions_m × yaws_rad`` (module docstring);
    ``already_seen`` samples (e.g. covered by the rest of the mission) count as covered from the start."""
    p = params or ViewPlanParams()
    pos = np.asarray(positions_m, float).reshape(-1, 3)
    yaw = np.asarray(yaws_rad, float).reshape(-1)
    cam = camera or ViewCamera()
    n_s = len(samples)
    coverable = np.zeros(n_s, bool)
    sets: list[NDArray[np.int64]] = []
    for i0 in range(0, len(pos), 256):  # in chunks: the full (positions, yaws, samples) array can reach 100s of MB
        seen = visible_samples(pos[i0:i0 + 256], yaw, samples, boxes, cam)
        if n_s:  # an arena without boxes has no faces to see
            coverable |= seen.reshape(-1, n_s).any(axis=0)
        sets.extend(np.flatnonzero(seen[i, j]) for i in range(len(seen)) for j in range(len(yaw)))
    covered = np.zeros(n_s, bool) if already_seen is None else np.asarray(already_seen, bool).copy()
    heap = [(-len(s), k) for k, s in enumerate(sets) if len(s)]
    heapq.heapify(heap)
    target = p.coverage_goal * int(coverable.sum())
    chosen: list[int] = []
    gains: list[int] = []
    while heap and len(chosen) < p.max_views and int((covered & coverable).sum()) < target:
        neg, k = heapq.heappop(heap)
        gain = int(np.count_nonzero(~covered[sets[k]]))
        if gain < -neg:  # stale upper bound: re-evaluate and push back (lazy greedy)
            if gain >= p.min_gain:
                heapq.heappush(heap, (-gain, k))
            continue
        if gain < p.min_gain:
            break
        chosen.append(k)
        gains.append(gain)
        covered[sets[k]] = True
    views = np.array([[*pos[k // len(yaw)], yaw[k % len(yaw)]] for k in chosen]).reshape(-1, 4)
    return ViewPlan(views, tuple(gains), covered & coverable, coverable)
