"""The referee's score of a map built in flight: OctoMap voxels against the true world (issue 7).

The true solids are the arena's boxes and the other static geoms a depth camera sees (the LDC poles, the PTZ
pole and housing, the black wall), as axis-aligned boxes; the floor slab is background (solid, not scored).
The semi-transparent nets are not in the rendered depth (nor in the geometric one, ``sim.ray_depth``), so they
are not scored. The score is ``nav.mapping.voxel_scores``: recall over the obstacles' exposed surface voxels,
false-positive rate over the free voxels (farther than one voxel from any solid).
"""

from __future__ import annotations

import mujoco
import numpy as np

from uavgnc.nav.mapping import OctoMapper
from uavgnc.nav.voxel_scoring import voxel_scores
from uavgnc.sim.arena import ArenaSpec

Box = tuple[float, float, float, float, float, float]
_STATIC_PREFIXES = ("pole:", "ptz:", "black_wall")


def world_solids(arena: ArenaSpec, model: mujoco.MjModel, data: mujoco.MjData, *, robots: bool = False) -> list[Box]:
    """Corner boxes ``(x0, y0, z0, x1, y1, z1)`` [m] of the arena's obstacles and static poles/PTZ geoms (and,
    with ``robots``, the ground robots where they are now: only for a world that stood still)."""
    out: list[Box] = [(*b.xy_min, 0.0, *b.xy_max, b.height) for b in arena.boxes]
    prefixes = (*_STATIC_PREFIXES, "robot:") if robots else _STATIC_PREFIXES
    for i in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, i) or ""
        if not name.startswith(prefixes):
            continue
        c, R, s, kind = data.geom_xpos[i], data.geom_xmat[i].reshape(3, 3), model.geom_size[i], model.geom_type[i]
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            half = np.abs(R) @ s
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            half = np.array([s[0], s[0], s[1]])
        else:
            half = np.full(3, s[0])
        lo, hi = c - half, c + half
        out.append((float(lo[0]), float(lo[1]), float(lo[2]), float(hi[0]), float(hi[1]), float(hi[2])))
    return out


def map_metrics(mapper: OctoMapper, arena: ArenaSpec, model: mujoco.MjModel, data: mujoco.MjData
                ) -> dict[str, float | int]:
    """``map_recall``, ``map_precision``, ``map_false_positive_rate`` and voxel counts of ``mapper``'s map."""
    sx, sy, sz = arena.size_m
    res = mapper.params.resolution_m
    lower, upper = (-sx / 2, -sy / 2, -res), (sx / 2, sy / 2, sz)
    floor: list[Box] = [(-sx / 2 - 3, -sy / 2 - 3, -0.5, sx / 2 + 3, sy / 2 + 3, 0.0)]
    s = voxel_scores(mapper.occupied_centres(), world_solids(arena, model, data), lower, upper, res,
                     background=floor)
    return {"map_recall": s.recall, "map_precision": s.precision, "map_false_positive_rate": s.false_positive_rate,
            "map_surface_voxels": s.n_surface, "map_clouds": mapper.n_clouds}
