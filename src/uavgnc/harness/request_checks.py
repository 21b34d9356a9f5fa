"""Requests the world or the vehicle cannot hold, found before anything flies (issue 14).

A command refuses a flight whose reference leaves the arena, goes below the floor or closer than a clearance
to its ceiling, enters a known obstacle, or asks for more speed or acceleration than the position controller
allows. Only what the arena file says is used (its extents and boxes): pads, robots and anything found in
flight are not obstacles here. Each function returns the reason as text (``None``: the request is fine).
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np

from uavgnc.fcu.control.position import PositionControlParams
from uavgnc.mission.flights import FlightParams, Shape, reference
from uavgnc.sim.arena import ArenaSpec

GRAVITY = 9.80665
CLEARANCE_M = 0.3
"""Distance [m] a reference keeps from the nets, the ceiling and the sides and tops of known boxes."""
_SAMPLE_M = 0.05


def point_problem(arena: ArenaSpec, p: Iterable[float], clearance_m: float = CLEARANCE_M) -> str | None:
    """Why the point ``p`` (map, m) cannot be flown to in ``arena``, or None."""
    x, y, z = (float(v) for v in p)
    hx, hy, height = arena.size_m[0] / 2, arena.size_m[1] / 2, arena.size_m[2]
    at = f"({x:.2f}, {y:.2f}, {z:.2f}) m"
    if abs(x) > hx - clearance_m or abs(y) > hy - clearance_m:
        return (f"{at} is outside arena {arena.name!r} (x within ±{hx - clearance_m:.2f} m, y within "
                f"±{hy - clearance_m:.2f} m: the walls at ±{hx:g} / ±{hy:g} m less {clearance_m:g} m)")
    if z <= 0.0:
        return f"{at} is not above the floor (z must be > 0 m)"
    if z >= height:
        return f"{at} is above the ceiling of arena {arena.name!r} ({height:g} m)"
    if z > height - clearance_m:
        return (f"{at} is too close to the ceiling of arena {arena.name!r} (z at most {height - clearance_m:.2f} m: "
                f"{height:g} m less {clearance_m:g} m)")
    for b in arena.boxes:
        if (abs(x - b.center_xy[0]) < b.footprint[0] / 2 + clearance_m
                and abs(y - b.center_xy[1]) < b.footprint[1] / 2 + clearance_m and z < b.height + clearance_m):
            return (f"{at} is inside obstacle {b.name!r} ({b.footprint[0]:g} x {b.footprint[1]:g} x {b.height:g} m "
                    f"at ({b.center_xy[0]:g}, {b.center_xy[1]:g}), with {clearance_m:g} m clearance)")
    return None


def path_problem(arena: ArenaSpec, points: np.ndarray, clearance_m: float = CLEARANCE_M) -> str | None:
    """Why the polyline through ``points`` (n × 3, map, m) cannot be flown, checked every 5 cm, or None."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    for i in range(len(pts)):
        if (why := point_problem(arena, pts[i], clearance_m)) is not None:
            return f"point {i + 1}: {why}"
        if i + 1 < len(pts):
            n = max(1, math.ceil(float(np.linalg.norm(pts[i + 1] - pts[i])) / _SAMPLE_M))
            for s in np.linspace(0.0, 1.0, n + 1)[1:-1]:
                if (why := point_problem(arena, pts[i] + s * (pts[i + 1] - pts[i]), clearance_m)) is not None:
                    return f"the leg from point {i + 1} to point {i + 2}: {why}"
    return None


def shape_problem(shape: Shape, params: FlightParams, arena: ArenaSpec,
                  limits: PositionControlParams | None = None, clearance_m: float = CLEARANCE_M) -> str | None:
    """Why a scripted ``shape`` with ``params`` flown from the arena's take-off point cannot be flown: its path
    over one period leaves the free space, or its peak horizontal speed or acceleration exceeds the position
    controller's ``max_speed_xy_m_s`` or g·tan(``max_tilt_rad``); None if it can."""
    lim = limits or PositionControlParams()
    start = np.array([arena.start_position[0], arena.start_position[1], arena.start_position[2] + params.altitude_m])
    if (why := point_problem(arena, start, clearance_m)) is not None:
        return f"--altitude {params.altitude_m:g}: the hover point {why}"
    if shape in (Shape.HOVER, Shape.TAKEOFF_LAND):
        return None
    if shape is Shape.STEP:
        end = start + np.array([params.step_m, 0.0, 0.0])
        why = path_problem(arena, np.stack([start, end]), clearance_m)
        return None if why is None else f"the {params.step_m:g} m step along x: {why}"
    period_s = 2 * math.pi / params.angular_rate_rad_s
    taus = np.linspace(0.0, params.ramp_s + period_s, 2000)
    refs = [reference(shape, params, start, arena.start_yaw_rad, float(t)) for t in taus]
    speed = max(math.hypot(r.velocity[0], r.velocity[1]) for r in refs)
    accel = max(math.hypot(r.acceleration[0], r.acceleration[1]) for r in refs)
    accel_max = GRAVITY * math.tan(lim.max_tilt_rad)
    rate = f"--angular-rate {params.angular_rate_rad_s:g} rad/s"
    if speed > lim.max_speed_xy_m_s:
        return (f"{rate}: the {shape.value} needs {speed:.2f} m/s, above the vehicle's horizontal speed limit "
                f"{lim.max_speed_xy_m_s:g} m/s")
    if accel > accel_max:
        return (f"{rate}: the {shape.value} needs {accel:.2f} m/s², above the {accel_max:.2f} m/s² of the "
                f"{math.degrees(lim.max_tilt_rad):g}° tilt limit")
    why = path_problem(arena, np.array([r.position for r in refs]), clearance_m)
    return None if why is None else f"the {shape.value} at --altitude {params.altitude_m:g}: {why}"
