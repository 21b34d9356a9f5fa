"""MJCF of the world content: marker textures on pads, robots, wall markers, the carrier, the PTZ camera and
the vehicle's cameras (thesis §4.2–4.4, §5.2; ARENAS.md).

Marker images are drawn by OpenCV (``sim.markers``). MJCF textures come only from files or builtins, so
the XML declares a ``builtin="flat"`` texture of the right size for each image and ``paint_textures`` writes
the pixels into ``model.tex_data`` after compiling (``sim.mjcf.build_model``); renderers upload textures
when they are created, so they see the markers.

Names: ``pad:<name>`` (textured when it has a marker), ``robot:<name>`` (mocap body, geoms ``robot:<name>``
and ``robot:<name>:top``), ``wallmarker:<name>``, body ``carrier`` with joints ``carrier:x|y|z|yaw``
(kinematically driven by ``sim.actors``, gravity compensated) and geoms ``carrier:*`` (``carrier:plate``
is the landing disk r_t, ``carrier:marker`` its ArUco), mocap body ``ptz`` with camera ``ptz`` and its
mount ``pole:ptz-mount``; vehicle cameras ``<prefix>:<camera>`` (and ``<prefix>:<camera>_right``).
Robots and the carrier collide with vehicles (contype = obstacle bit, conaffinity 0) but not with the floor.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
from numpy.typing import NDArray

from uavgnc.core.camera_geometry import R_OPTICAL_MUJOCO, mount_rotation
from uavgnc.core.rotations import rotmat_to_quat
from uavgnc.sim.arena import ArenaSpec, Pad
from uavgnc.sim.camera_specs import PIXEL_PITCH_M, RESOLUTIONS, CameraSpec, vehicle_cameras
from uavgnc.sim.content import CarrierSpec, GroundRobot, PtzSpec, WallMarker, carrier_state
from uavgnc.sim.markers import marker_texture
from uavgnc.sim.vehicles import vehicle_spec

OBSTACLE_BIT = 2
WHITE = (0.95, 0.95, 0.95)
_MARKER_THICKNESS_M = 0.001
_CAMERA_QUAT_IN_OPTICAL = (0.0, 1.0, 0.0, 0.0)  # MuJoCo camera frame in the optical frame: 180° about x


def _f(*values: float) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _sub(parent: ET.Element, tag: str, **attrs: object) -> ET.Element:
    return ET.SubElement(parent, tag, {k: str(v) for k, v in attrs.items()})


def _quat(R: NDArray[np.float64]) -> str:
    return _f(*rotmat_to_quat(R))


# --- marker images ---------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=16)
def marker_textures(arena: ArenaSpec) -> dict[str, NDArray[np.uint8]]:
    """Texture name → RGB image of every marker in ``arena`` (cached per arena)."""
    d = arena.aruco_dictionary
    out: dict[str, NDArray[np.uint8]] = {}
    for p in arena.pads:
        if p.marker:
            out[f"pad:{p.name}"] = marker_texture(p.marker, p.marker_size_m or 0.5 * p.size, (p.size, p.size),
                                                  p.rgba[:3], 1.0, d)
    for r in arena.robots:
        out[f"robot:{r.name}"] = marker_texture(r.marker, r.marker_size_m, r.top_plate_m, WHITE, 0.0, d, r.label)
    for w in arena.wall_markers:
        s = w.marker_size_m * 4 / 3  # the sheet: marker plus a one-module white margin
        out[f"wallmarker:{w.name}"] = marker_texture(w.marker, w.marker_size_m, (s, s), WHITE, 1.0, d)
    if arena.carrier is not None:
        c = arena.carrier
        out["carrier:marker"] = marker_texture(c.marker, c.marker_size_m, (c.marker_size_m,) * 2, WHITE, 0.0, d)
    return out


def _textured_material(asset: ET.Element, name: str, image: NDArray[np.uint8]) -> str:
    h, w = image.shape[:2]
    _sub(asset, "texture", name=name, type="2d", builtin="flat", width=w, height=h, rgb1="1 1 1")
    _sub(asset, "material", name=name, texture=name, specular="0.1", shininess="0.1")
    return name


def paint_textures(model: mujoco.MjModel, arena: ArenaSpec) -> None:
    """Write the marker images of ``arena`` into the compiled model's placeholder textures."""
    for name, image in marker_textures(arena).items():
        tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXTURE, name)
        if tid < 0:
            raise KeyError(f"the model has no texture {name!r}: was it built by sim.mjcf.build_mjcf?")
        n = image.size
        if model.tex_nchannel[tid] != 3 or model.tex_width[tid] * model.tex_height[tid] * 3 != n:
            raise ValueError(f"texture {name!r} has another size than its image {image.shape}")
        adr = int(model.tex_adr[tid])
        model.tex_data[adr:adr + n] = image.reshape(-1)


# --- static content --------------------------------------------------------------------------------------
def pad_look(asset: ET.Element, pad: Pad, arena: ArenaSpec) -> dict[str, str]:
    """Geom attributes giving the pad its colour or its marker texture."""
    if not pad.marker:
        return {"rgba": _f(*pad.rgba)}
    name = f"pad:{pad.name}"
    return {"material": _textured_material(asset, name, marker_textures(arena)[name])}


def _wall_marker(wb: ET.Element, asset: ET.Element, w: WallMarker, arena: ArenaSpec) -> None:
    b = arena.box(w.box)
    (cx, cy), (fx, fy) = b.center_xy, b.footprint
    normal, centre = {"north": ((0, 1, 0), (cx + w.offset_m, cy + fy / 2)),
                      "south": ((0, -1, 0), (cx + w.offset_m, cy - fy / 2)),
                      "east": ((1, 0, 0), (cx + fx / 2, cy + w.offset_m)),
                      "west": ((-1, 0, 0), (cx - fx / 2, cy + w.offset_m))}[w.face]
    z_axis = np.array(normal, dtype=float)
    y_axis = np.array([0.0, 0.0, 1.0])
    R = np.column_stack([np.cross(y_axis, z_axis), y_axis, z_axis])
    name = f"wallmarker:{w.name}"
    image = marker_textures(arena)[name]
    s = w.marker_size_m * 4 / 3
    pos = np.array([*centre, w.z_m]) + z_axis * _MARKER_THICKNESS_M / 2
    _sub(wb, "geom", name=name, type="box", pos=_f(*pos), quat=_quat(R), size=_f(s / 2, s / 2, _MARKER_THICKNESS_M / 2),
         material=_textured_material(asset, name, image), contype=0, conaffinity=0)


def _robot(wb: ET.Element, asset: ET.Element, r: GroundRobot, arena: ArenaSpec) -> None:
    (x0, y0), (x1, y1) = r.centre_bounds
    body = _sub(wb, "body", name=f"robot:{r.name}", mocap="true", pos=_f((x0 + x1) / 2, (y0 + y1) / 2, 0.0))
    _sub(body, "geom", name=f"robot:{r.name}", type="cylinder", pos=_f(0, 0, r.height_m / 2),
         size=_f(r.radius_m, r.height_m / 2), rgba=_f(*r.rgba), contype=OBSTACLE_BIT, conaffinity=0)
    px, py = r.top_plate_m
    name = f"robot:{r.name}"
    _sub(body, "geom", name=f"robot:{r.name}:top", type="box", pos=_f(0, 0, r.height_m + _MARKER_THICKNESS_M / 2),
         size=_f(px / 2, py / 2, _MARKER_THICKNESS_M / 2), contype=0, conaffinity=0,
         material=_textured_material(asset, name, marker_textures(arena)[name]))


def _carrier(wb: ET.Element, asset: ET.Element, c: CarrierSpec, arena: ArenaSpec) -> None:
    """CARRIER-1 (Table 2.8) as a kinematic body: slide x/y/z + yaw hinge, driven by ``sim.actors``."""
    v = vehicle_spec("carrier1")
    lay, geo = v.layout(), v.geometry
    p0, _ = carrier_state(c, 0.0)
    body = _sub(wb, "body", name="carrier", pos=_f(*p0), gravcomp="1")
    for axis, vec in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")):
        _sub(body, "joint", name=f"carrier:{axis}", type="slide", axis=vec, damping="0", armature="0")
    _sub(body, "joint", name="carrier:yaw", type="hinge", axis="0 0 1", damping="0")
    solid = {"contype": OBSTACLE_BIT, "conaffinity": 0}
    visual = {"contype": 0, "conaffinity": 0, "group": 2, "mass": 0}
    _sub(body, "geom", name="carrier:body", type="box", pos=_f(*lay.body_center),
         size=_f(*(s / 2 for s in v.body_size_m)), mass=_f(v.takeoff_mass_kg), rgba="0.15 0.15 0.17 1", **solid)
    for i, (rotor, motor) in enumerate(zip(geo.rotors, lay.motor_centers, strict=True)):
        _sub(body, "geom", name=f"carrier:arm{i}", type="capsule", fromto=_f(*lay.body_center[:2], lay.body_center[2],
             motor[0], motor[1], lay.body_center[2]), size=_f(0.6 * v.motor_radius_m), rgba="0.1 0.1 0.1 1", **visual)
        _sub(body, "geom", name=f"carrier:rotor{i}", type="cylinder", pos=_f(rotor.x_m, rotor.y_m, rotor.z_m),
             size=_f(geo.propeller_diameter_m / 2, 0.002), rgba="0.5 0.5 0.5 0.3", **visual)
    assert lay.plate_center is not None  # CARRIER-1 has its landing disk (r_t = 0.25 m, §5.2)
    top = lay.plate_center[2] + 0.0015
    _sub(body, "geom", name="carrier:plate", type="cylinder", pos=_f(*lay.plate_center),
         size=_f(v.top_plate_radius_m, 0.0015), rgba="0.9 0.9 0.9 1", mass="0", **solid)
    s = c.marker_size_m
    _sub(body, "geom", name="carrier:marker", type="box", pos=_f(0, 0, top + _MARKER_THICKNESS_M / 2),
         size=_f(s / 2, s / 2, _MARKER_THICKNESS_M / 2), contype=0, conaffinity=0, mass="0",
         material=_textured_material(asset, "carrier:marker", marker_textures(arena)["carrier:marker"]))


def _camera_intrinsics(spec_w: int, spec_h: int, K: NDArray[np.float64]) -> dict[str, str]:
    """MJCF camera attributes for focal lengths in pixels (f_u ≠ f_v allowed) at a render size."""
    return {"resolution": f"{spec_w} {spec_h}", "focalpixel": _f(K[0, 0], K[1, 1]), "principalpixel": "0 0",
            "sensorsize": _f(spec_w * PIXEL_PITCH_M, spec_h * PIXEL_PITCH_M)}


def ptz_camera_spec(ptz: PtzSpec) -> CameraSpec:
    """The PTZ optics at zoom 1 as a ``CameraSpec`` (mounting fields unused: it is set by pan and tilt)."""
    return CameraSpec("ptz", ptz.resolution, ptz.hfov_rad, ptz.vfov_rad, rate_hz=ptz.rate_hz,
                      latency_s=ptz.latency_s)


def _ptz(wb: ET.Element, ptz: PtzSpec) -> None:
    x, y, z = ptz.position_m
    _sub(wb, "geom", name="pole:ptz-mount", type="cylinder", pos=_f(x, y, (z - 0.05) / 2),
         size=_f(ptz.mount_radius_m, (z - 0.05) / 2), rgba="0.6 0.6 0.6 1", contype=OBSTACLE_BIT,
         conaffinity=OBSTACLE_BIT, condim=3)
    body = _sub(wb, "body", name="ptz", mocap="true", pos=_f(*ptz.position_m),
                quat=_quat(mount_rotation(ptz.pan_rad, ptz.tilt_rad)))
    _sub(body, "geom", name="ptz:housing", type="sphere", pos="0 0 -0.07", size="0.05", rgba="0.85 0.85 0.85 1",
         contype=0, conaffinity=0, group=2)
    spec = ptz_camera_spec(ptz)
    _sub(body, "camera", name="ptz", pos="0 0 0", quat=_f(*_CAMERA_QUAT_IN_OPTICAL),
         **_camera_intrinsics(*spec.render_size(), spec.K))


def add_world_content(wb: ET.Element, asset: ET.Element, arena: ArenaSpec) -> None:
    """Robots, wall markers, the carrier and the PTZ of ``arena`` (pads are textured by ``pad_look``).

    Call it after the vehicle body, so that the vehicle's joints stay first in ``qpos``/``qvel``.
    """
    for w in arena.wall_markers:
        _wall_marker(wb, asset, w, arena)
    for r in arena.robots:
        _robot(wb, asset, r, arena)
    if arena.carrier is not None:
        _carrier(wb, asset, arena.carrier, arena)
    if arena.ptz is not None:
        _ptz(wb, arena.ptz)


def add_vehicle_cameras(body: ET.Element, vehicle: str, prefix: str) -> None:
    """MuJoCo cameras ``<prefix>:<camera>`` of ``vehicle_cameras(vehicle)`` in the vehicle body."""
    for cam in vehicle_cameras(vehicle):
        R = cam.R_BC @ R_OPTICAL_MUJOCO
        attrs = _camera_intrinsics(*cam.render_size(), cam.K)
        _sub(body, "camera", name=f"{prefix}:{cam.name}", pos=_f(*cam.position_m), quat=_quat(R), **attrs)
        if cam.baseline_m > 0:
            right = np.asarray(cam.position_m) + cam.R_BC[:, 0] * cam.baseline_m
            _sub(body, "camera", name=f"{prefix}:{cam.name}_right", pos=_f(*right), quat=_quat(R), **attrs)


def offscreen_size_px(arena: ArenaSpec, vehicle: str) -> tuple[int, int]:
    """Smallest offscreen framebuffer that fits every camera's render size."""
    sizes = [c.render_size() for c in vehicle_cameras(vehicle)]
    if arena.ptz is not None:
        sizes.append(ptz_camera_spec(arena.ptz).render_size())
    sizes.append(RESOLUTIONS["QQVGA"])
    return max(s[0] for s in sizes), max(s[1] for s in sizes)


def camera_clip_planes(arena: ArenaSpec, near_m: float, far_m: float) -> dict[str, str]:
    """``<visual><map>`` znear/zfar (MuJoCo scales them by the model extent) for clip planes in metres."""
    extent = max(arena.size_m) / 2
    return {"znear": _f(near_m / extent), "zfar": _f(far_m / extent)}


__all__ = ["add_vehicle_cameras", "add_world_content", "camera_clip_planes", "marker_textures", "offscreen_size_px",
           "pad_look", "paint_textures", "ptz_camera_spec"]
