"""MJCF world builder: an ``ArenaSpec`` and a ``VehicleSpec`` → MuJoCo XML.

Geom names carry a prefix that classifies contacts: ``floor``, ``obstacle:<name>``, ``net:<side>``,
``pad:<name>``, ``pole:<name>`` and the vehicle's ``uav:body``, ``uav:motor<i>``, ``uav:gear<i>``,
``uav:rotor<i>`` (discs), ``uav:arm<i>`` (visual), ``uav:plate``. Rotor i has a site ``rotor<i>`` at its
hub and a ``<general>`` actuator ``motor<i>``: ``ctrl`` = commanded thrust [N] ∈ [0, f_max] and ``act`` =
delivered thrust [N] through a first-order lag (``dyntype="filterexact"``, ``dynprm`` = τ). Its gear
``0 0 1 0 0 −spin·k_m`` applies the thrust along body z at the hub and the drag torque −spin·k_m·f about
body z (``core.airframe`` conventions; thesis §1.4.2).

Collision bits: the floor is bit 0, obstacles/nets/poles bit 1, solid vehicle parts both bits; rotor
discs bit 1 only (they can strike obstacles but never touch the floor); pads, arms are visual only. Arms
and rotor discs are in geom group 1, which the vehicle's own cameras do not draw (``sim.cameras``).
Rendering is set up for fast offscreen CPU frames: no shadows, no multisampling (DESIGN.md); clip planes
at ``SimParams.camera_near_m`` / ``camera_far_m``. World content (marker textures, robots, wall markers,
carrier, PTZ, vehicle cameras) comes from ``sim.world_content``; the marker pixels are written by
``build_model``, which is what ``SimEngine`` compiles (``build_mjcf`` alone gives blank marker textures).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco

from uavgnc.sim.arena import BLACK_WALL_SEGMENT_XY, ArenaSpec, BoxObstacle
from uavgnc.sim.params import SimParams
from uavgnc.sim.vehicles import VehicleSpec
from uavgnc.sim.world_content import (
    add_vehicle_cameras,
    add_world_content,
    camera_clip_planes,
    offscreen_size_px,
    pad_look,
    paint_textures,
)

GROUND_BIT = 1
OBSTACLE_BIT = 2
VEHICLE_PREFIX = "uav"
_FLOOR_MARGIN_M = 2.0  # floor beyond the nets (spectator area) [m]
_DISC_HALF_THICKNESS_M = 0.002
_FLOOR_GRID_M = 2.0  # render grid of the floor plane [m]: coarse, the lights are directional (fast CPU frames)


def _f(*values: float) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _sub(parent: ET.Element, tag: str, **attrs: object) -> ET.Element:
    return ET.SubElement(parent, tag, {k: str(v) for k, v in attrs.items()})


def _darker(rgb: tuple[float, ...], k: float) -> tuple[float, ...]:
    return tuple(max(0.0, min(1.0, c * k)) for c in rgb)


def _box_material(asset: ET.Element, box: BoxObstacle, index: int) -> str | None:
    if box.texture == "plain":
        return None
    name = f"obstacle:{box.name}"
    rgb = box.rgba[:3]
    if box.texture == "cardboard":
        # glued printed texture: random dark specks; probability and resolution vary per box so that
        # neighbouring boxes do not look identical to visual odometry (rgb2 = rgb1: a "flat" cube texture
        # paints its bottom face with rgb2, which leaks onto the sides of non-cubic boxes).
        _sub(asset, "texture", name=name, type="cube", builtin="flat", mark="random",
             random=_f(0.10 + 0.03 * (index % 5)), rgb1=_f(*rgb), rgb2=_f(*rgb), markrgb=_f(*_darker(rgb, 0.35)),
             width=96 + 16 * (index % 4), height=96 + 16 * (index % 4))
    else:
        _sub(asset, "texture", name=name, type="cube", builtin="checker", rgb1=_f(*rgb),
             rgb2=_f(*_darker(rgb, 0.5)), width=64, height=64)
    _sub(asset, "material", name=name, texture=name, texuniform="true", rgba=_f(1, 1, 1, box.rgba[3]))
    return name


def _world(root: ET.Element, asset: ET.Element, arena: ArenaSpec) -> ET.Element:
    wb = _sub(root, "worldbody")
    for light in arena.lights:
        _sub(wb, "light", name=f"light:{light.name}", pos=_f(*light.position), dir=_f(*light.direction),
             diffuse=_f(*light.diffuse), directional=str(light.directional).lower(), castshadow="false")
    fl = arena.floor
    tex = {"name": "floor", "type": "2d", "builtin": fl.builtin, "rgb1": _f(*fl.rgb1), "rgb2": _f(*fl.rgb2),
           "width": fl.texels, "height": fl.texels}
    if fl.mark != "none":
        tex.update(mark=fl.mark, markrgb=_f(*fl.markrgb), random=_f(fl.random))
    _sub(asset, "texture", **tex)
    # MuJoCo draws a uniformly mapped (texuniform) plane with one texture image every 2 / texrepeat metres
    # (its plane spans [-1, 1] in texture units; measured on renders), not 1 / texrepeat as the XML
    # reference reads: texrepeat = 2 / tile_m gives tiles of tile_m metres.
    _sub(asset, "material", name="floor", texture="floor", texuniform="true",
         texrepeat=_f(2 / fl.tile_m, 2 / fl.tile_m), reflectance="0")
    # half sizes rounded up to whole tiles so the tile edges (LDC 2022 tape grid) fall on whole metres
    hx, hy = (math.ceil((h + _FLOOR_MARGIN_M) / fl.tile_m) * fl.tile_m for h in arena.half_extents_xy)
    _sub(wb, "geom", name="floor", type="plane", size=_f(hx, hy, _FLOOR_GRID_M), material="floor",
         contype=GROUND_BIT, conaffinity=GROUND_BIT, condim=3)
    solid = {"contype": OBSTACLE_BIT, "conaffinity": OBSTACLE_BIT, "condim": 3}
    for i, b in enumerate(arena.boxes):
        mat = _box_material(asset, b, i)
        look = {"material": mat} if mat else {"rgba": _f(*b.rgba)}
        _sub(wb, "geom", name=f"obstacle:{b.name}", type="box", pos=_f(*b.center_xy, b.height / 2),
             size=_f(b.footprint[0] / 2, b.footprint[1] / 2, b.height / 2), **look, **solid)
    if arena.nets:
        (X, Y, Z), t = arena.size_m, arena.net_thickness_m
        nets = {"north": ((0, Y / 2 + t / 2), (X / 2 + t, t / 2)), "south": ((0, -Y / 2 - t / 2), (X / 2 + t, t / 2)),
                "east": ((X / 2 + t / 2, 0), (t / 2, Y / 2)), "west": ((-X / 2 - t / 2, 0), (t / 2, Y / 2))}
        for side, (c, h) in nets.items():
            _sub(wb, "geom", name=f"net:{side}", type="box", pos=_f(*c, Z / 2), size=_f(*h, Z / 2),
                 rgba=_f(*arena.net_rgba), **solid)
    if arena.black_wall:  # drawn just inside the south net; the net itself is what a contact hits
        (X, Y, Z), (x0, x1) = arena.size_m, (BLACK_WALL_SEGMENT_XY[0][0], BLACK_WALL_SEGMENT_XY[1][0])
        _sub(wb, "geom", name="black_wall", type="box", pos=_f((x0 + x1) / 2, -Y / 2 + 0.01, Z / 2),
             size=_f((x1 - x0) / 2, 0.01, Z / 2), rgba=_f(0.02, 0.02, 0.02, 1.0), contype=0, conaffinity=0)
    for p in arena.poles:
        _sub(wb, "geom", name=f"pole:{p.name}", type="cylinder", pos=_f(*p.center_xy, p.height / 2),
             size=_f(p.radius, p.height / 2), rgba=_f(*p.rgba), **solid)
    for p in arena.pads:
        _sub(wb, "geom", name=f"pad:{p.name}", type="box", pos=_f(*p.center_xy, p.z + p.thickness_m / 2),
             size=_f(p.size / 2, p.size / 2, p.thickness_m / 2), **pad_look(asset, p, arena), contype=0, conaffinity=0)
    return wb


def vehicle_body(parent: ET.Element, vehicle: VehicleSpec, params: SimParams, prefix: str = VEHICLE_PREFIX,
                 pos: tuple[float, float, float] = (0.0, 0.0, 0.0), yaw_rad: float = 0.0) -> ET.Element:
    """Append the vehicle body (free joint, geoms, rotor sites) under ``parent``; returns the body element.

    Sites are ``rotor<i>`` for the main vehicle (prefix ``uav``) and ``<prefix>:rotor<i>`` otherwise.
    """
    lay = vehicle.layout()
    geo = vehicle.geometry
    solid = {"contype": GROUND_BIT | OBSTACLE_BIT, "conaffinity": GROUND_BIT | OBSTACLE_BIT, "condim": 3}
    visual = {"contype": 0, "conaffinity": 0, "mass": 0, "group": 1}
    body = _sub(parent, "body", name=prefix, pos=_f(*pos), quat=_f(math.cos(yaw_rad / 2), 0, 0, math.sin(yaw_rad / 2)))
    _sub(body, "freejoint", name=f"{prefix}:root")
    _sub(body, "geom", name=f"{prefix}:body", type="box", pos=_f(*lay.body_center),
         size=_f(*(s / 2 for s in vehicle.body_size_m)), mass=_f(vehicle.body_mass_kg), rgba="0.15 0.15 0.17 1",
         **solid)
    disc = ({"contype": OBSTACLE_BIT, "conaffinity": OBSTACLE_BIT, "mass": 0, "condim": 3, "group": 1}
            if params.rotor_disc_collision else visual)
    site_prefix = "" if prefix == VEHICLE_PREFIX else f"{prefix}:"
    for i, (rotor, motor) in enumerate(zip(geo.rotors, lay.motor_centers, strict=True)):
        _sub(body, "geom", name=f"{prefix}:motor{i}", type="cylinder", pos=_f(*motor),
             size=_f(vehicle.motor_radius_m, vehicle.motor_height_m / 2), mass=_f(vehicle.motor_mass_kg),
             rgba="0.3 0.3 0.32 1", **solid)
        _sub(body, "geom", name=f"{prefix}:arm{i}", type="capsule", fromto=_f(*lay.body_center[:2], lay.body_center[2],
             motor[0], motor[1], lay.body_center[2]), size=_f(0.6 * vehicle.motor_radius_m), rgba="0.1 0.1 0.1 1",
             **visual)
        colour = "0.2 0.6 1.0 0.35" if rotor.spin > 0 else "1.0 0.5 0.2 0.35"  # CCW blue, CW orange
        _sub(body, "geom", name=f"{prefix}:rotor{i}", type="cylinder", pos=_f(rotor.x_m, rotor.y_m, rotor.z_m),
             size=_f(geo.propeller_diameter_m / 2, _DISC_HALF_THICKNESS_M), rgba=colour, **disc)
        _sub(body, "site", name=f"{site_prefix}rotor{i}", pos=_f(rotor.x_m, rotor.y_m, rotor.z_m), size="0.005")
    for i, (top, foot) in enumerate(lay.legs):
        _sub(body, "geom", name=f"{prefix}:gear{i}", type="capsule", fromto=_f(*top, *foot),
             size=_f(vehicle.gear.radius_m), mass=_f(vehicle.gear.mass_per_leg_kg),
             friction=_f(vehicle.gear.friction, 0.005, 0.0001), rgba="0.05 0.05 0.05 1", **solid)
    if lay.plate_center is not None:
        _sub(body, "geom", name=f"{prefix}:plate", type="cylinder", pos=_f(*lay.plate_center),
             size=_f(vehicle.top_plate_radius_m, 0.0015), mass=_f(vehicle.top_plate_mass_kg), rgba="0.9 0.9 0.9 1",
             **solid)
    _sub(body, "site", name=f"{site_prefix}imu", pos="0 0 0", size="0.005")
    add_vehicle_cameras(body, vehicle.sensor_suite, prefix)
    return body


def vehicle_actuators(actuator: ET.Element, vehicle: VehicleSpec, prefix: str = VEHICLE_PREFIX) -> None:
    """One ``<general>`` actuator per rotor: thrust [N] with motor lag τ and saturation at f_max."""
    geo = vehicle.geometry
    site_prefix = "" if prefix == VEHICLE_PREFIX else f"{prefix}:"
    for i, rotor in enumerate(geo.rotors):
        _sub(actuator, "general", name=f"{site_prefix}motor{i}", site=f"{site_prefix}rotor{i}",
             gear=_f(0, 0, 1, 0, 0, -rotor.spin * geo.torque_to_thrust_m), dyntype="filterexact",
             dynprm=_f(vehicle.motor_time_constant_s), ctrllimited="true",
             ctrlrange=_f(0, geo.max_thrust_per_rotor_n))


def build_mjcf(arena: ArenaSpec, vehicle: VehicleSpec, params: SimParams | None = None) -> str:
    """MJCF XML of ``arena`` with ``vehicle`` resting on its gear at the arena's start position.

    Args:
        arena: the world.
        vehicle: the simulated multirotor (body ``uav``).
        params: timestep, integrator, gravity, rotor-disc collisions, offscreen size (default ``SimParams()``).

    Returns:
        The XML text, ready for ``mujoco.MjModel.from_xml_string``.
    """
    params = params or SimParams()
    root = ET.Element("mujoco", model=f"uavgnc-{arena.name}-{vehicle.name}")
    _sub(root, "compiler", angle="radian", autolimits="true")
    _sub(root, "option", timestep=_f(params.timestep_s), integrator=params.integrator,
         gravity=_f(0, 0, -params.gravity_m_s2))
    vis = _sub(root, "visual")
    _sub(vis, "quality", shadowsize=0, offsamples=0)
    need_w, need_h = offscreen_size_px(arena, vehicle.sensor_suite)
    _sub(vis, "global", offwidth=max(params.offscreen_width_px, need_w),
         offheight=max(params.offscreen_height_px, need_h))
    _sub(vis, "map", **camera_clip_planes(arena, params.camera_near_m, params.camera_far_m))
    _sub(vis, "headlight", ambient="0.35 0.35 0.35", diffuse="0.3 0.3 0.3", specular="0 0 0")
    _sub(root, "statistic", center=_f(0, 0, arena.size_m[2] / 2), extent=_f(max(arena.size_m) / 2))
    asset = _sub(root, "asset")
    wb = _world(root, asset, arena)
    x, y, z = arena.start_position
    lay = vehicle.layout()
    vehicle_body(wb, vehicle, params, pos=(x, y, z - lay.foot_bottom_z), yaw_rad=arena.start_yaw_rad)
    add_world_content(wb, asset, arena)
    vehicle_actuators(_sub(root, "actuator"), vehicle)
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def build_model(arena: ArenaSpec, vehicle: VehicleSpec, params: SimParams | None = None) -> mujoco.MjModel:
    """The compiled MuJoCo model of ``build_mjcf(arena, vehicle, params)`` with the marker textures painted."""
    model = mujoco.MjModel.from_xml_string(build_mjcf(arena, vehicle, params))
    paint_textures(model, arena)
    return model
