"""A mapping tour: the views that let the depth camera see every known obstacle face, flown as tour goals.

``guidance.view_planning`` chooses the views (a greedy set cover of the known map's face samples); this module
gives it the candidates the tour can fly to — cells on a ``spacing_m`` lattice of the tour's own planning grid
that are free at each of ``altitudes_m`` (the clearances, nets and keep-out zones of ``mission.tour``), each at
``yaw_count`` headings — and orders the chosen views together with the pads the localization needs
(``mapping_goals``) into ``WaypointTour`` goal rows ``(x, y, z, yaw)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from uavgnc.core.known_map import KnownMap
from uavgnc.core.params import check_positive, unit
from uavgnc.guidance.view_planning import ViewCamera, ViewPlan, ViewPlanParams, face_samples, plan_views
from uavgnc.mission.tour import WaypointTour, nearest_neighbour_order


@dataclass(frozen=True)
class ViewTourParams:
    """Where the candidate views are and how many the plan takes."""

    altitudes_m: tuple[float, ...] = unit("m", (0.8, 1.5, 2.2, 2.7), "candidate view altitudes (≤ 3 m nets)")
    spacing_m: float = unit("m", 0.3, "candidate positions on this lattice of the planning grid")
    yaw_count: int = unit("", 8, "candidate headings per position, evenly spaced")
    plan: ViewPlanParams = field(default=ViewPlanParams(coverage_goal=0.98, min_gain=2),
                                 metadata={"unit": "", "doc": "set cover (guidance.view_planning)"})

    def __post_init__(self) -> None:
        check_positive("ViewTourParams", spacing_m=self.spacing_m, yaw_count=self.yaw_count)
        if not self.altitudes_m or any(not (math.isfinite(a) and a > 0) for a in self.altitudes_m):
            raise ValueError(f"ViewTourParams.altitudes_m must be positive altitudes, got {self.altitudes_m!r}")


def view_candidates(tour: WaypointTour, altitudes_m: Sequence[float], spacing_m: float) -> np.ndarray:
    """``(n, 3)`` [m]: the centres of every ``spacing_m``-th cell of ``tour.grid`` that is free in the tour's
    planning occupancy at each altitude."""
    step = max(1, round(spacing_m / tour.grid.resolution_m))
    out = []
    for z in altitudes_m:
        free = ~tour.occupancy_at(z)
        cells = np.argwhere(free[::step, ::step]) * step
        xy = tour.grid.center_of(cells)
        out.append(np.column_stack([xy, np.full(len(xy), float(z))]))
    return np.vstack(out) if out else np.zeros((0, 3))


def plan_tour_views(tour: WaypointTour, known_map: KnownMap, camera: ViewCamera,
                    params: ViewTourParams | None = None) -> ViewPlan:
    """The views covering ``known_map``'s faces from where ``tour`` can fly (module docstring)."""
    p = params or ViewTourParams()
    boxes = known_map.corner_boxes()
    samples = face_samples(boxes, known_map.lower_m, known_map.upper_m, p.plan.sample_spacing_m)
    yaws = np.arange(p.yaw_count) * (2 * math.pi / p.yaw_count)
    return plan_views(view_candidates(tour, p.altitudes_m, p.spacing_m), yaws, samples, boxes, camera, p.plan)


def mapping_goals(start_xy: Sequence[float], views: np.ndarray, pads_xy: Sequence[Sequence[float]],
                  pad_altitude_m: float) -> np.ndarray:
    """Goal rows ``(x, y, z, yaw)``: the views and the pads (at ``pad_altitude_m``, heading kept) in
    nearest-neighbour order by 3-D distance from ``start_xy`` at the pad altitude, then back to the start."""
    pads = np.column_stack([np.asarray(pads_xy, float).reshape(-1, 2), np.full((len(pads_xy), 1), pad_altitude_m),
                            np.full((len(pads_xy), 1), math.nan)])
    every = np.vstack([np.asarray(views, float).reshape(-1, 4), pads])
    start = np.array([float(start_xy[0]), float(start_xy[1]), pad_altitude_m])
    order = nearest_neighbour_order(start, every[:, :3])
    home = np.array([[start[0], start[1], pad_altitude_m, math.nan]])
    return np.vstack([every[order], home])
