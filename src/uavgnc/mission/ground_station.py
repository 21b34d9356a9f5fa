"""The team's ground station in LDC 2021 (thesis §4.3: "the ground control station was ... used for the
teleoperation of the fixed PTZ camera"): it points the PTZ over the field on a schedule of its own, runs the
marker detector on the PTZ images and sends the ground robots' sightings, in ``map``, to the companion.

The schedule (``plan_ptz_views``) is a greedy cover of the known free floor by PTZ views. Every free 1 m cell
(no known box, ``net_margin_m`` from the nets) that the PTZ sees over the known boxes (a line of sight sampled
every 0.1 m against the box heights) needs the zoom that makes the shortest side of a robot's marker of
side ``s`` at distance ``d`` at least ``s_min`` pixels wide (``f₁`` the focal length at zoom 1 [px]), the
marker lying flat on the robot's top and seen at the tilt θ, so foreshortened by sin θ: ``z = s_min·d /
(f₁·s·sin θ)``; cells that would need more than the largest zoom, or are seen more than
``max_off_normal_rad`` off the marker's normal, are left to the drone. The
farthest uncovered cell starts a view: pan and tilt at it, its zoom; the view covers every uncovered cell
inside ``fov_use`` of its half fields of view that needs no more zoom. Views are swept in pan order, each held
``dwell_frames`` frames. A sighting is Camera2Map (eq. 4.26) for a camera at rest: ``t_MT = p_MC + R_MC t_CT``
with ``R_MC`` from the commanded pan and tilt (the PTZ's pose is told to the team, ARENAS.md).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavgnc.core.camera_geometry import mount_rotation
from uavgnc.core.detections import MarkerDetection
from uavgnc.core.known_map import KnownMap
from uavgnc.core.mission_messages import PtzCommand, TargetSighting
from uavgnc.core.params import check_positive, unit

Array = NDArray[np.float64]


@dataclass(frozen=True)
class PtzBriefing:
    """What the team knows of the PTZ (ARENAS.md defaults): optical centre [m], fields of view at zoom 1
    [rad], image width [px], largest zoom, frame rate [Hz], pan and tilt limits [rad]."""

    position_m: tuple[float, float, float]
    hfov_rad: float
    vfov_rad: float
    width_px: int
    max_zoom: float
    rate_hz: float
    pan_home_rad: float = 0.0
    pan_range_rad: float = math.pi
    tilt_min_rad: float = -math.pi / 2
    tilt_max_rad: float = math.pi / 2

    @property
    def focal_px(self) -> float:
        """Focal length at zoom 1 [px] (square pixels)."""
        return self.width_px / 2 / math.tan(self.hfov_rad / 2)


@dataclass(frozen=True)
class GroundStationParams:
    """The ground station's schedule and detector use."""

    marker_size_m: float = unit("m", 0.19, "side of the robots' ArUco (§4.3)")
    robot_top_m: float = unit("m", 0.09, "height of the robots' tops above the floor")
    min_marker_px: float = unit("px", 24.0, "marker side the schedule aims for at a view's far cells")
    fov_use: float = unit("-", 0.8, "share of the half fields of view a view counts as covered")
    dwell_frames: int = 3
    cell_m: float = unit("m", 1.0, "floor cells the schedule covers")
    net_margin_m: float = unit("m", 0.3, "cells closer to the nets are left out")
    max_off_normal_rad: float = unit("rad", math.radians(78.0), "cells seen more obliquely are left out")
    robot_ids: tuple[int, ...] = tuple(range(21, 27))

    def __post_init__(self) -> None:
        check_positive("GroundStationParams", marker_size_m=self.marker_size_m, min_marker_px=self.min_marker_px,
                       fov_use=self.fov_use, dwell_frames=self.dwell_frames, cell_m=self.cell_m)


@dataclass(frozen=True)
class PtzView:
    """One view of the schedule: pan, tilt [rad], zoom, and the floor cells (x, y) [m] it covers."""

    pan_rad: float
    tilt_rad: float
    zoom: float
    cells: Array


def _line_of_sight(known_map: KnownMap, a: Array, b: Array, step_m: float = 0.1) -> bool:
    """Whether the segment a → b passes above every known box (sampled every ``step_m``; end cells excluded)."""
    n = max(2, int(np.linalg.norm(b - a) / step_m))
    for s in np.linspace(0.0, 1.0, n)[1:-1]:
        p = a + s * (b - a)
        if known_map.ground_height(float(p[0]), float(p[1])) > p[2]:
            return False
    return True


def free_floor_cells(known_map: KnownMap, cell_m: float = 1.0, net_margin_m: float = 0.3) -> Array:
    """Centres (n × 2) [m] of the cells of side ``cell_m`` whose centre is off every known box and at least
    ``net_margin_m`` + half a cell from the nets."""
    lo, hi = np.array(known_map.lower_m[:2]), np.array(known_map.upper_m[:2])
    xs = np.arange(lo[0] + cell_m / 2, hi[0], cell_m)
    ys = np.arange(lo[1] + cell_m / 2, hi[1], cell_m)
    out = [(x, y) for x in xs for y in ys
           if known_map.ground_height(float(x), float(y)) == 0.0
           and min(x - lo[0], hi[0] - x, y - lo[1], hi[1] - y) >= cell_m / 2 + net_margin_m - 1e-9]
    return np.array(out, dtype=float).reshape(-1, 2)


def _pan_tilt(p_MC: Array, q: Array) -> tuple[float, float, float]:
    d = q - p_MC
    horizontal = math.hypot(d[0], d[1])
    return math.atan2(d[1], d[0]), math.atan2(-d[2], horizontal), float(np.linalg.norm(d))


def plan_ptz_views(known_map: KnownMap, ptz: PtzBriefing, params: GroundStationParams | None = None) -> list[PtzView]:
    """The PTZ schedule: views covering the free floor the PTZ can see (see the module docstring)."""
    p = params or GroundStationParams()
    c = np.array(ptz.position_m, dtype=float)
    cells = free_floor_cells(known_map, p.cell_m, p.net_margin_m)
    pts = np.column_stack((cells, np.full(len(cells), p.robot_top_m)))
    seen = np.array([_line_of_sight(known_map, c, q) for q in pts], dtype=bool)
    cells, pts = cells[seen], pts[seen]
    angles = np.array([_pan_tilt(c, q) for q in pts]).reshape(-1, 3)
    grazing = np.sin(np.clip(angles[:, 1], 1e-3, None))  # the flat marker's shortest side shrinks by sin(tilt)
    need = p.min_marker_px * angles[:, 2] / (ptz.focal_px * p.marker_size_m * grazing)
    keep = (need <= ptz.max_zoom) & (angles[:, 1] >= math.pi / 2 - p.max_off_normal_rad)
    cells, angles, need = cells[keep], angles[keep], np.maximum(need[keep], 1.0)
    uncovered = np.ones(len(cells), dtype=bool)
    views: list[PtzView] = []
    while uncovered.any():
        k = int(np.flatnonzero(uncovered)[np.argmax(angles[uncovered, 2])])
        pan, tilt, zoom = float(angles[k, 0]), float(angles[k, 1]), float(need[k])
        half_h = math.atan(math.tan(ptz.hfov_rad / 2) / zoom) * p.fov_use
        half_v = math.atan(math.tan(ptz.vfov_rad / 2) / zoom) * p.fov_use
        dpan = np.abs(np.remainder(angles[:, 0] - pan + math.pi, 2 * math.pi) - math.pi)
        inside = uncovered & (dpan <= half_h) & (np.abs(angles[:, 1] - tilt) <= half_v) & (need <= zoom + 1e-9)
        inside[k] = True
        views.append(PtzView(pan, tilt, zoom, cells[inside]))
        uncovered &= ~inside
    off = [math.remainder(v.pan_rad - ptz.pan_home_rad, 2 * math.pi) for v in views]
    return [views[i] for i in np.argsort(off, kind="stable")]


class GroundStation:
    """Points the PTZ through ``views`` and turns its marker detections into map-frame sightings.

    Args:
        views: the schedule (``plan_ptz_views``), swept back and forth.
        ptz: the PTZ as briefed.
        params: schedule and detector use.
    """

    def __init__(self, views: Sequence[PtzView], ptz: PtzBriefing, params: GroundStationParams | None = None) -> None:
        if not views:
            raise ValueError("the PTZ schedule has no views: the PTZ sees no free floor")
        self.views = list(views)
        self.ptz = ptz
        self.params = params or GroundStationParams()
        self._frame_us = round(1e6 / ptz.rate_hz)
        order = list(range(len(self.views)))
        self._sweep = order + order[-2:0:-1]  # back and forth: no jump across the field
        self.sightings_sent = 0

    def pointing(self, t_us: int) -> PtzCommand:
        """The view held at ``t_us``."""
        k = (t_us // (self._frame_us * self.params.dwell_frames)) % len(self._sweep)
        v = self.views[self._sweep[k]]
        return PtzCommand(t_us, v.pan_rad, v.tilt_rad, v.zoom)

    def sightings(self, detections: Sequence[MarkerDetection], pointing: PtzCommand) -> list[TargetSighting]:
        """Robot markers of one PTZ frame (taken at ``pointing``) in ``map``: eq. 4.26 for a camera at rest."""
        R_MC = mount_rotation(pointing.pan_rad, pointing.tilt_rad)
        p_MC = np.array(self.ptz.position_m, dtype=float)
        out = []
        for d in detections:
            if d.marker_id not in self.params.robot_ids or d.pose is None:
                continue
            cov = np.asarray(d.pose.covariance, dtype=float)[:3, :3]
            out.append(TargetSighting(d.t_us, d.marker_id, p_MC + R_MC @ np.asarray(d.pose.position),
                                      R_MC @ cov @ R_MC.T, "ptz"))
        self.sightings_sent += len(out)
        return out
