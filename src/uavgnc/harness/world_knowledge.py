"""What the organisers tell a team about an arena before a round: the ``core.known_map.KnownMap`` of a world.

ARENAS.md: LDC 2021 and 2022 give the obstacles (with heights) and the pads; LDC 2020 gives only the poles
(``include_boxes=False`` and ``include_pads=False`` model an unknown field). The fixed PTZ camera's pole stands
where ARENAS.md says and is part of the known obstacles (as the box around it, up to its top). Ground robots
and their markers are never part of the known map.
"""

from __future__ import annotations

from uavgnc.core.known_map import KnownMap, MapBox
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.markers import parse_marker


def known_map(arena: ArenaSpec, *, include_boxes: bool = True, include_pads: bool = True) -> KnownMap:
    """The known map of ``arena``: its flight volume, boxes and the ArUco pads (id → marker centre)."""
    sx, sy, sz = arena.size_m
    boxes = tuple(MapBox(tuple(b.center_xy), tuple(b.footprint), float(b.height)) for b in arena.boxes) \
        if include_boxes else ()
    if include_boxes and arena.ptz is not None:  # the PTZ's mounting pole (sim.world_content: up to 5 cm below it)
        x, y, z = (float(v) for v in arena.ptz.position_m)
        d = 2 * float(arena.ptz.mount_radius_m)
        boxes = (*boxes, MapBox((x, y), (d, d), z - 0.05))
    markers: dict[int, tuple[float, float, float]] = {}
    if include_pads:
        for pad in arena.pads:
            if not pad.marker:
                continue
            kind, payload = parse_marker(pad.marker)
            if kind == "aruco":
                x, y = (float(v) for v in pad.center_xy)
                markers[int(payload)] = (x, y, float(pad.z + pad.thickness_m))
    start = tuple(float(v) for v in arena.start_position)
    return KnownMap((-sx / 2, -sy / 2, 0.0), (sx / 2, sy / 2, float(sz)), boxes, markers,
                    (start[0], start[1], start[2]), float(arena.start_yaw_rad))
