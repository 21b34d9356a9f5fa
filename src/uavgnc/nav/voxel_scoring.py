"""How well a map found the world: occupied voxels against ground-truth boxes (the referee's score of issue 7,
``harness.map_scoring``). Pure functions on voxel centres and corner boxes ``(x0, y0, z0, x1, y1, z1)`` [m]."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import binary_dilation

from uavgnc.nav.mapping import bin_points, grid_shape
from uavgnc.nav.marker_localization import Box


@dataclass(frozen=True)
class VoxelScores:
    """Map quality against ground-truth boxes (``voxel_scores``); counts in voxels.

    Attributes:
        n_surface: visible surface voxels of the true obstacles inside the bounds.
        n_found: surface voxels with an occupied voxel within the tolerance.
        n_occupied: occupied voxels inside the bounds.
        n_true_positive: occupied voxels within the tolerance of a true obstacle.
        n_free: voxels farther than the tolerance from every obstacle.
        n_false_positive: occupied voxels among those free ones.
        recall: n_found / n_surface [−]; precision: n_true_positive / n_occupied [−];
        false_positive_rate: n_false_positive / n_free [−].
    """

    n_surface: int
    n_found: int
    n_occupied: int
    n_true_positive: int
    n_free: int
    n_false_positive: int

    @property
    def recall(self) -> float:
        return self.n_found / self.n_surface if self.n_surface else float("nan")

    @property
    def precision(self) -> float:
        return self.n_true_positive / self.n_occupied if self.n_occupied else float("nan")

    @property
    def false_positive_rate(self) -> float:
        return self.n_false_positive / self.n_free if self.n_free else float("nan")


def solid_grid(boxes: Sequence[Box], lower_m: ArrayLike, upper_m: ArrayLike, resolution_m: float) -> NDArray[np.bool_]:
    """3-D grid (``grid_shape``) of the cells whose cube overlaps a box ``(x0, y0, z0, x1, y1, z1)`` [m] with
    a positive volume (a face lying on a cell boundary does not fill the cell beyond it)."""
    lo, shape = grid_shape(lower_m, upper_m, resolution_m)
    edges = [lo[a] + np.arange(shape[a] + 1) * resolution_m for a in range(3)]
    eps = 1e-6 * resolution_m
    solid = np.zeros(shape, dtype=bool)
    for i, box in enumerate(boxes):
        b = np.asarray(box, dtype=float).ravel()
        if b.shape != (6,) or not np.all(np.isfinite(b)) or np.any(b[3:] <= b[:3]):
            raise ValueError(f"boxes[{i}] must be (x0, y0, z0, x1, y1, z1) [m] with x1 > x0 etc., got {box!r}")
        sel = [(edges[a][:-1] < b[3 + a] - eps) & (edges[a][1:] > b[a] + eps) for a in range(3)]
        solid[np.ix_(*sel)] = True
    return solid


def voxel_scores(occupied_centres: ArrayLike, boxes: Sequence[Box], lower_m: ArrayLike, upper_m: ArrayLike,
                 resolution_m: float, tolerance_cells: int = 1, *, background: Sequence[Box] = ()) -> VoxelScores:
    """Recall, precision and false-positive rate of occupied voxels against axis-aligned boxes.

    Definition (fair to a depth sensor): on the grid of ``resolution_m`` covering ``[lower, upper]`` [m]
    (``lower`` a multiple of the map resolution makes its cells the OctoMap voxels), a cell is *solid* when
    it overlaps a true box with a positive volume (``solid_grid``). Voxels inside a solid can never be
    observed, so the obstacle voxels scored for recall are the *surface* voxels: solid cells with at least
    one face neighbour inside the bounds that is not solid (the floor, a wall or a net counts when given
    as a box; box faces resting on the floor, against another box or on the bounds are not surfaces). A
    surface voxel is *found* when an occupied voxel lies within ``tolerance_cells`` (Chebyshev distance in
    cells) of it: a surface on a cell boundary is hit on either side of it by beams with a depth noise of a
    few centimetres. An occupied voxel is a true positive when it lies within the tolerance of a solid cell;
    *free* cells are those farther than the tolerance from every solid cell, and an occupied free cell is a
    false positive. Recall = found / surface; precision = true positives / occupied; false-positive rate =
    false positives / free cells (all free cells in the bounds, observed or not).

    ``background`` boxes (e.g. the floor slab below z = 0) are solid — they hide faces and their voxels are
    not false positives — but their surfaces are not scored for recall (obstacles only).
    """
    if not (isinstance(tolerance_cells, int) and tolerance_cells >= 0):
        raise ValueError(f"tolerance_cells must be an integer >= 0, got {tolerance_cells!r}")
    scored = solid_grid(boxes, lower_m, upper_m, resolution_m)
    solid = scored | solid_grid(background, lower_m, upper_m, resolution_m) if len(background) else scored
    occ = bin_points(occupied_centres, lower_m, upper_m, resolution_m)
    padded = np.pad(solid, 1, constant_values=True)  # outside the bounds counts as solid: no surface there
    exposed = np.zeros_like(solid)
    for a in range(3):
        for step in (-1, 1):
            exposed |= ~np.roll(padded, step, axis=a)[1:-1, 1:-1, 1:-1]
    surface = scored & exposed
    cube = np.ones((3, 3, 3), dtype=bool)
    t = tolerance_cells
    near_occ = binary_dilation(occ, cube, iterations=t) if t else occ
    near_solid = binary_dilation(solid, cube, iterations=t) if t else solid
    return VoxelScores(n_surface=int(surface.sum()), n_found=int((surface & near_occ).sum()),
                       n_occupied=int(occ.sum()), n_true_positive=int((occ & near_solid).sum()),
                       n_free=int((~near_solid).sum()), n_false_positive=int((occ & ~near_solid).sum()))
