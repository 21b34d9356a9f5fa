"""OctoMap mapping from stereo point clouds (thesis §1.2.5 "Maps", §4.3–4.4; Hornung et al. 2013, ref. [79]).

``OctoMapper`` wraps the real OctoMap (``pyoctomap.OcTree``): each cloud, in the ``map`` frame with the
sensor origin, is inserted by OctoMap's own batch ``insertPointCloud`` with a maximum range (rays longer than
``max_range_m`` only clear space up to that range), which ray-casts every beam, updates the log-odds of the
free voxels it crosses by ``logit(prob_miss)`` and of the end voxel by ``logit(prob_hit)``, clamped to
``[clamp_min, clamp_max]``; a voxel is occupied when its probability exceeds ``occupancy_threshold``.
OctoMap's voxels are aligned with the origin: voxel ``k`` along an axis covers ``[k·res, (k+1)·res)``.

Queries for the planners: ``is_occupied``, ``occupancy`` (probability, NaN = unknown), ``classify``
(−1 unknown, 0 free, 1 occupied), ``occupied_centres``, dense ``occupancy_grid_3d`` and ``slice_2d`` (the
altitude band of §4.4.3). Dense grids follow ``guidance.grids.GridSpec.covering``: cell ``(i, j[, k])`` of
a grid covering ``[lower, upper]`` with side ``resolution`` has its centre at ``lower + (i + ½)·res`` and
the shape is ``ceil((upper − lower)/res)``; a cell is occupied when it contains the centre of an occupied
voxel (grids with ``lower`` a multiple of the map resolution and the same resolution are the voxels
themselves). ``write_bt``/``OctoMapper.read_bt`` store the maximum-likelihood tree as an OctoMap ``.bt``
file (opens in octovis). The elevation grid of §5.1.2 lives in ``nav.elevation``.

The voxel sets and grids read the leaves of the maximum-likelihood tree without files or a Python loop over
nodes: ``OcTree.write()`` streams the live tree in OctoMap's ``.ot`` layout (depth first, children 0..7, each
node a float32 log-odds and a byte whose bit i says that child i exists), a numba kernel walks that stream
into the leaves' keys and depths, and OctoMap's ``toMaxLikelihood`` + ``prune`` (which ``writeBinary`` applies
before writing a ``.bt``) are replayed on the leaf list: the same leaves, in the same order, as reading back
the ``.bt`` and iterating its leaves. The table is cached until the next insertion; grids and slices expand
only the leaves that meet their bounds.

``nav.voxel_scoring`` compares occupied voxels with ground-truth boxes.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyoctomap
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.messages import PointCloud
from uavgnc.core.params import check_positive, unit
from uavgnc.core.rotations import quat_to_rotmat
from uavgnc.core.transforms import Transform
from uavgnc.nav.octree_stream import key_centres, max_likelihood_prune, ot_nodes, split_classes, stream_leaves

Array = NDArray[np.float64]
UNKNOWN, FREE, OCCUPIED = -1, 0, 1

@dataclass(frozen=True)
class OctoMapParams:
    """OctoMap sensor model (Hornung et al. 2013; the defaults are OctoMap's own, also RTAB-Map's).

    Attributes:
        resolution_m: voxel side [m] (0.1 m: the thesis' local planning resolution, §4.3.4).
        max_range_m: beams are integrated up to this range [m]; longer ones only clear space up to it
            (assumed 5 m: the ZED's depth error z² σ_d /(f b) is 8 cm there, below one voxel).
        prob_hit, prob_miss: occupancy probability of a voxel hit by / traversed by a beam [−].
        clamp_min, clamp_max: probability clamping thresholds [−] (keep the map updatable).
        occupancy_threshold: a voxel is occupied above this probability [−].
    """

    resolution_m: float = unit("m", 0.1, "voxel side")
    max_range_m: float = unit("m", 5.0, "maximum beam range")
    prob_hit: float = unit("", 0.7, "hit probability")
    prob_miss: float = unit("", 0.4, "miss probability")
    clamp_min: float = unit("", 0.1192, "lower clamping probability")
    clamp_max: float = unit("", 0.971, "upper clamping probability")
    occupancy_threshold: float = unit("", 0.5, "occupied above this probability")

    def __post_init__(self) -> None:
        check_positive("OctoMapParams", resolution_m=self.resolution_m, max_range_m=self.max_range_m)
        for name in ("prob_hit", "prob_miss", "clamp_min", "clamp_max", "occupancy_threshold"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and 0.0 < v < 1.0):
                raise ValueError(f"OctoMapParams.{name} must be a probability in (0, 1), got {v!r}")
        if not self.prob_miss < 0.5 < self.prob_hit:
            raise ValueError(f"OctoMapParams needs prob_miss < 0.5 < prob_hit, got {self.prob_miss!r}, "
                             f"{self.prob_hit!r}")
        if not self.clamp_min < self.occupancy_threshold < self.clamp_max:
            raise ValueError("OctoMapParams needs clamp_min < occupancy_threshold < clamp_max")


def cloud_to_map(cloud: PointCloud, T_MC: Transform) -> tuple[Array, Array]:
    """Points of ``cloud`` (in its camera optical frame C) in ``map``: ``p_M = R_MC p_C + t_MC`` (eq. 1.1),
    with the sensor origin ``t_MC`` [m]; ``T_MC`` is the camera's pose (e.g. localization ∘ extrinsics)."""
    R = quat_to_rotmat(T_MC.rotation)
    pts = np.einsum("nk,jk->nj", np.asarray(cloud.points, dtype=float), R) + T_MC.translation  # no threaded BLAS
    return pts, np.array(T_MC.translation, dtype=float)


def grid_shape(lower_m: ArrayLike, upper_m: ArrayLike, resolution_m: float) -> tuple[Array, tuple[int, ...]]:
    """(lower, shape) of the grid covering ``[lower, upper]`` with cells of ``resolution_m`` [m], as
    ``guidance.grids.GridSpec.covering``."""
    lo, hi = np.asarray(lower_m, dtype=float).ravel(), np.asarray(upper_m, dtype=float).ravel()
    if lo.shape != hi.shape or np.any(hi <= lo) or not np.all(np.isfinite(np.r_[lo, hi])):
        raise ValueError(f"grid bounds need finite upper > lower on every axis, got {tuple(lo)} .. {tuple(hi)}")
    if not (math.isfinite(resolution_m) and resolution_m > 0):
        raise ValueError(f"grid resolution_m must be > 0, got {resolution_m!r}")
    shape = np.maximum(1, np.ceil((hi - lo) / resolution_m - 1e-9)).astype(int)
    return lo, tuple(int(n) for n in shape)


def bin_points(points_m: ArrayLike, lower_m: ArrayLike, upper_m: ArrayLike, resolution_m: float) -> NDArray[np.bool_]:
    """Grid (see ``grid_shape``) whose cells contain at least one of the points (n, ndim) [m]."""
    lo, shape = grid_shape(lower_m, upper_m, resolution_m)
    pts = np.asarray(points_m, dtype=float).reshape(-1, len(lo)) if np.size(points_m) else np.zeros((0, len(lo)))
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    idx = np.floor((pts - lo) / resolution_m).astype(np.int64)
    inside = np.all((idx >= 0) & (idx < np.asarray(shape)), axis=1)
    out = np.zeros(shape, dtype=bool)
    out[tuple(idx[inside].T)] = True
    return out


class OctoMapper:
    """An OctoMap built from point clouds in ``map`` (see the module docstring).

    Args:
        params: sensor model and resolution.

    Attributes:
        tree: the ``pyoctomap.OcTree`` (insertion is lazy: read it through ``sync()``).
        n_points, n_clouds: points and clouds inserted so far.

    Point queries (``occupancy``, ``classify``, ``is_occupied``) search the tree point by point (a few µs
    each); planners wanting many should take a dense grid (``occupancy_grid_3d``, ``slice_2d``) once.
    """

    def __init__(self, params: OctoMapParams | None = None) -> None:
        self.params = params or OctoMapParams()
        self.tree = self._new_tree(self.params.resolution_m)
        self.n_points = 0  # points inserted so far
        self.n_clouds = 0
        self._leaves: tuple[Array, Array, NDArray[np.bool_]] | None = None  # see _leaf_table
        self._classes: dict[bool, tuple[Array, Array, Array]] = {}  # its occupied / free leaves (split_classes)
        self._expanded: dict[bool, Array] = {}  # full voxel sets of the cached leaf table (_voxels)
        self._stale = False  # inner nodes not yet updated since the last insertion

    def sync(self) -> pyoctomap.OcTree:
        """The tree with its inner nodes up to date (insertion is lazy; queries call this)."""
        if self._stale:
            self.tree.updateInnerOccupancy()
            self._stale = False
        return self.tree

    def _new_tree(self, resolution_m: float) -> pyoctomap.OcTree:
        p = self.params
        tree = pyoctomap.OcTree(resolution_m)
        tree.setProbHit(p.prob_hit)
        tree.setProbMiss(p.prob_miss)
        tree.setClampingThresMin(p.clamp_min)
        tree.setClampingThresMax(p.clamp_max)
        tree.setOccupancyThres(p.occupancy_threshold)
        return tree

    # --- input ---------------------------------------------------------------------------------------------
    def insert_cloud(self, points_map: ArrayLike, sensor_origin_map: ArrayLike) -> int:
        """Insert points (N, 3) [m] in ``map`` seen from ``sensor_origin_map`` (3,) [m], ray casting every beam
        up to ``max_range_m`` (OctoMap ``insertPointCloud``); non-finite points are dropped. Returns the
        number of points inserted."""
        pts = np.asarray(points_map, dtype=float).reshape(-1, 3)
        origin = np.asarray(sensor_origin_map, dtype=float).reshape(3)
        if not np.all(np.isfinite(origin)):
            raise ValueError(f"sensor_origin_map must be finite, got {origin!r}")
        pts = np.ascontiguousarray(pts[np.all(np.isfinite(pts), axis=1)])
        if len(pts):
            # lazy: pyoctomap would otherwise refresh every inner node of the tree after each cloud
            self.tree.insertPointCloud(pts, origin, max_range=self.params.max_range_m, lazy_eval=True)
            self._leaves = None
            self._stale = True
        self.n_points += len(pts)
        self.n_clouds += 1
        return len(pts)

    def insert_point_cloud(self, cloud: PointCloud, T_MC: Transform) -> int:
        """Insert a ``PointCloud`` of a camera whose optical frame has pose ``T_MC`` in ``map``."""
        return self.insert_cloud(*cloud_to_map(cloud, T_MC))

    # --- point queries -------------------------------------------------------------------------------------
    def occupancy(self, points_m: ArrayLike) -> Array:
        """Occupancy probability of the voxels containing the points (n, 3) [m]; NaN where unknown."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
        out = np.full(len(pts), np.nan)
        tree = self.sync()
        for i, p in enumerate(pts):
            node = tree.search(p) if np.all(np.isfinite(p)) else None
            if node is not None:
                out[i] = node.getOccupancy()
        return out

    def classify(self, points_m: ArrayLike) -> NDArray[np.int8]:
        """``OCCUPIED`` (1), ``FREE`` (0) or ``UNKNOWN`` (−1) for each point (n, 3) [m]."""
        p = self.occupancy(points_m)
        out = np.where(p > self.params.occupancy_threshold, OCCUPIED, FREE).astype(np.int8)
        out[np.isnan(p)] = UNKNOWN
        return out

    def is_occupied(self, point_m: ArrayLike) -> bool:
        """True if the voxel containing the point (3,) [m] is known and occupied (unknown is not)."""
        return bool(self.classify(np.asarray(point_m, dtype=float).reshape(1, 3))[0] == OCCUPIED)

    # --- voxel sets ----------------------------------------------------------------------------------------
    def _leaf_table(self) -> tuple[Array, Array, NDArray[np.bool_]]:
        """(centres (n, 3) [m], sides (n,) [m], occupied (n,)) of the leaves of the pruned maximum-likelihood
        tree (same occupied/free voxels as the live map, far fewer leaves), depth first as OctoMap iterates
        them, cached until the next insertion (see the module docstring)."""
        if self._leaves is None:
            log_odds, children = ot_nodes(self.tree)
            threshold = np.float32(self.tree.getOccupancyThresLog())  # OctoMap: occupied when log-odds >= it
            key, depth, occ, n_read = stream_leaves(children, log_odds, threshold)
            if n_read != len(children):
                raise ValueError(f"OctoMap .ot stream of {len(children)} nodes is inconsistent (read {n_read})")
            key, depth, occ = max_likelihood_prune(key, depth, occ)
            centres, sizes = key_centres(key, depth, float(self.tree.getResolution()))
            self._leaves = (centres, sizes, occ)
            self._classes = dict(zip((True, False), split_classes(centres, sizes, occ), strict=True))
            self._expanded = {}
        return self._leaves

    def _voxels(self, occupied: bool, box: tuple[Array, Array] | None = None) -> Array:
        """Centres (n, 3) [m] of all finest-resolution voxels that are occupied (or free), pruned leaves
        expanded; with ``box`` = (lower, upper) [m] only those of the leaves whose cube comes within one leaf
        side of the box (a superset of the voxels in it: callers filter exactly). The full sets are cached."""
        self._leaf_table()
        centres, sizes, extent = self._classes[occupied]
        if box is not None and np.all(extent[0] >= box[0]) and np.all(extent[1] <= box[1]):
            box = None  # every leaf lies inside the box: the cached full set
        if box is None and occupied in self._expanded:
            return self._expanded[occupied]
        if box is not None:
            for axis in (2, 0, 1):  # the altitude first: slices keep a thin band
                c, margin = centres[:, axis], 1.5 * sizes  # half a side plus a side
                sel = (c + margin >= box[0][axis]) & (c - margin <= box[1][axis])
                centres, sizes = centres[sel], sizes[sel]
        res = self.tree.getResolution()
        out = [centres[np.isclose(sizes, res)]]
        for s in np.unique(sizes[~np.isclose(sizes, res)]):
            k = round(s / res)
            offs = (np.stack(np.meshgrid(*[np.arange(k)] * 3, indexing="ij"), -1).reshape(-1, 3) + 0.5) * res - s / 2
            c = centres[sizes == s]
            out.append((c[:, None, :] + offs[None]).reshape(-1, 3))
        voxels = np.concatenate(out) if out else np.zeros((0, 3))
        if box is None:
            self._expanded[occupied] = voxels
        return voxels

    def occupied_centres(self, lower_m: ArrayLike | None = None, upper_m: ArrayLike | None = None) -> Array:
        """Centres (n, 3) [m] of the occupied voxels (at the map resolution), optionally only those inside
        ``[lower, upper]``."""
        c = self._voxels(True)
        if lower_m is None and upper_m is None:
            return c.copy()  # the cached set stays untouched
        if lower_m is not None:
            c = c[np.all(c >= np.asarray(lower_m, dtype=float), axis=1)]
        if upper_m is not None:
            c = c[np.all(c <= np.asarray(upper_m, dtype=float), axis=1)]
        return c

    def free_centres(self) -> Array:
        """Centres (n, 3) [m] of the known free voxels (at the map resolution)."""
        return self._voxels(False).copy()

    # --- dense grids ---------------------------------------------------------------------------------------
    def occupancy_grid_3d(self, lower_m: ArrayLike, upper_m: ArrayLike, resolution_m: float | None = None, *,
                          unknown_occupied: bool = False) -> NDArray[np.bool_]:
        """Boolean grid ``[ix, iy, iz]`` over ``[lower, upper]`` [m] (cell convention of the module docstring):
        True where a cell holds an occupied voxel centre (or, with ``unknown_occupied``, no known one)."""
        res = self.params.resolution_m if resolution_m is None else resolution_m
        lo, shape = grid_shape(lower_m, upper_m, res)
        box = (lo, lo + np.asarray(shape) * res)  # the cells' extent (bin_points keeps the voxels inside it)
        occ = bin_points(self._voxels(True, box), lower_m, upper_m, res)
        if unknown_occupied:
            occ |= ~(occ | bin_points(self._voxels(False, box), lower_m, upper_m, res))
        return occ

    def slice_2d(self, z_band_m: tuple[float, float], lower_xy_m: ArrayLike, upper_xy_m: ArrayLike,
                 resolution_m: float | None = None, *, unknown_occupied: bool = False) -> NDArray[np.bool_]:
        """2-D grid ``[ix, iy]`` over ``[lower_xy, upper_xy]`` [m]: True where an occupied voxel whose centre
        lies in the altitude band ``[z_lo, z_hi]`` [m] is in the column (§4.4.3: only obstacles at a height
        relevant for the flight altitude). A depth sensor maps only the outline of a solid obstacle: with
        ``unknown_occupied`` the columns without any known voxel in the band (never seen at that altitude,
        such as an obstacle's inside) are blocked too, which gives the obstacles' footprints."""
        lo, hi = (float(v) for v in z_band_m)
        if not hi >= lo:
            raise ValueError(f"altitude band must have z_hi >= z_lo, got {z_band_m!r}")
        res = self.params.resolution_m if resolution_m is None else resolution_m
        lo_xy, shape = grid_shape(lower_xy_m, upper_xy_m, res)
        box = (np.r_[lo_xy, lo], np.r_[lo_xy + np.asarray(shape) * res, hi])  # the band over the cells' extent

        def band(c: Array) -> NDArray[np.bool_]:
            return bin_points(c[(c[:, 2] >= lo) & (c[:, 2] <= hi), :2], lower_xy_m, upper_xy_m, res)

        occ = band(self._voxels(True, box))
        return occ | ~band(self._voxels(False, box)) if unknown_occupied else occ

    # --- files ---------------------------------------------------------------------------------------------
    def _write_ml(self, path: Path) -> Path:
        """Write the pruned maximum-likelihood ``.bt`` of a copy: OctoMap's ``writeBinary`` thresholds and
        prunes the tree it writes, and the live map keeps its probabilities."""
        with tempfile.TemporaryDirectory() as tmp:
            full = str(Path(tmp) / "map.ot")
            if not self.sync().write(full):
                raise OSError(f"OctoMap could not write {full}")
            copy = self.tree.read(full)
            if copy is None or not copy.writeBinary(str(path)):
                raise OSError(f"OctoMap could not write {path}")
        return path

    def write_bt(self, path: str | os.PathLike[str]) -> Path:
        """Write the maximum-likelihood map as an OctoMap binary ``.bt`` file (opens in octovis); the live map
        keeps its probabilities."""
        return self._write_ml(Path(path))

    @classmethod
    def read_bt(cls, path: str | os.PathLike[str], params: OctoMapParams | None = None) -> OctoMapper:
        """A mapper holding the map of an OctoMap ``.bt`` file (its resolution replaces ``params``')."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no OctoMap file {path}")
        mapper = cls(params)
        if not mapper.tree.readBinary(str(path)):
            raise ValueError(f"{path} is not an OctoMap binary (.bt) file")
        res = float(mapper.tree.getResolution())
        if not math.isclose(res, mapper.params.resolution_m):
            mapper.params = dataclasses.replace(mapper.params, resolution_m=res)
        return mapper
