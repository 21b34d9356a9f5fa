"""Arena files: YAML → ``uavgnc.sim.arena.ArenaSpec``, with errors that name the file, the field and the value.

Schema (every number is a default a file can change; unknown keys are errors)::

    name: ldc2021                 # required
    base: ldc                     # optional: start from a built-in arena (or a path relative to this file);
                                  # top-level keys here replace the base's, ``defaults`` merge per kind
    description: text
    size_m: [20, 10, 3]           # x, y, z extents [m], origin at the floor centre
    nets: true
    net: {rgba: [r, g, b, a], thickness_m: 0.02}
    floor: {builtin: flat, mark: random, rgb1: [...], rgb2: [...], markrgb: [...], random: 0.25,
            texels: 512, tile_m: 2.0}
    start_position: [x, y, z]     # z = surface height there
    start_yaw_rad: 0.0
    lights: [{name, position, direction, diffuse, directional}]
    defaults: {box: {...}, pad: {...}, pole: {...}}   # merged under every item of that kind
    boxes: [{name, center_xy, footprint, height, texture, rgba}]
    pads:  [{name, center_xy, size, rgba, z, on_box, marker, marker_size_m, thickness_m}]
           # ``on_box: <box name>`` puts the pad on that box's top (z = its height; centre defaults to the box's)
    poles: [{name, center_xy, radius, height, rgba}]
    robots: [{name, region_min_xy, region_max_xy, marker, speed_m_s, radius_m, height_m, marker_size_m, label,
              turn_rate_hz, bounce_jitter_rad, rgba}]          # ground robots (sim.content.GroundRobot)
    wall_markers: [{name, box, face, marker, marker_size_m, offset_m, z_m}]
    carrier: {trajectory, center_m, radius_m, omega_rad_s, phase_rad, line_start_xy, line_end_xy, speed_m_s,
              yaw_rad, marker, marker_size_m}                 # or null (sim.content.CarrierSpec)
    ptz: {position_m, hfov_rad, vfov_rad, max_zoom, pan_rad, tilt_rad, resolution, rate_hz, mount_radius_m,
          pan_home_rad, pan_range_rad, tilt_min_rad, tilt_max_rad, latency_s}
                                                              # or null (sim.content.PtzSpec)
    aruco_dictionary: DICT_4X4_50 # OpenCV dictionary of every ArUco marker

Built-in files live in ``uavgnc/data/arenas`` (read with ``importlib.resources``).
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import yaml

from uavgnc.io.named_files import builtin_names, looks_like_path, read_named
from uavgnc.sim.arena import ArenaSpec, BoxObstacle, FloorTexture, Light, Pad, Pole, SpecError
from uavgnc.sim.content import CarrierSpec, GroundRobot, PtzSpec, WallMarker

_TOP_KEYS = ("name", "base", "description", "size_m", "nets", "black_wall", "net", "floor", "start_position",
             "start_yaw_rad", "lights", "defaults", "boxes", "pads", "poles", "robots", "wall_markers", "carrier",
             "ptz", "aruco_dictionary")
_NET_KEYS = ("rgba", "thickness_m")
_KINDS: dict[str, tuple[str, type]] = {"boxes": ("box", BoxObstacle), "pads": ("pad", Pad), "poles": ("pole", Pole),
                                       "robots": ("robot", GroundRobot), "wall_markers": ("wall_marker", WallMarker)}
_MAX_BASE_DEPTH = 8


class ArenaFileError(ValueError):
    """A bad arena file: the message names the file, the field path (e.g. ``boxes[2].footprint``) and the value."""


def _fields(cls: type) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(all field names, required field names) of a dataclass."""
    fs = dataclasses.fields(cls)
    missing = dataclasses.MISSING
    required = tuple(f.name for f in fs if f.default is missing and f.default_factory is missing)
    return tuple(f.name for f in fs), required


def builtin_arena_names() -> tuple[str, ...]:
    """Names of the built-in arena files (``ldc``, ``ldc2020``, ``ldc2021``, ``ldc2022``, ``flyart``)."""
    return builtin_names("arenas")


def _resolve(path_or_name: str | os.PathLike[str], relative_to: Path | None = None) -> tuple[str, str]:
    """(source label, text) of an arena given as a file path or a built-in name."""
    return read_named(path_or_name, "arenas", "arena", ArenaFileError, relative_to)


def _raw(path_or_name: str | os.PathLike[str], relative_to: Path | None, depth: int) -> tuple[str, dict[str, Any]]:
    """The file's mapping with its ``base`` chain merged in (base files are validated on their own first)."""
    source, text = _resolve(path_or_name, relative_to)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ArenaFileError(f"{source}: invalid YAML: {e}") from e
    if not isinstance(data, dict):
        raise ArenaFileError(f"{source}: the file must hold a mapping of arena fields, got {type(data).__name__}")
    _check_keys(source, "", data, _TOP_KEYS)
    if "base" not in data:
        return source, data
    base = data["base"]
    if not isinstance(base, str) or not base:
        raise ArenaFileError(f"{source}: base must be a built-in arena name or a file path, got {base!r}")
    if depth >= _MAX_BASE_DEPTH:
        raise ArenaFileError(f"{source}: base chain deeper than {_MAX_BASE_DEPTH} (a cycle?), at base {base!r}")
    here = Path(source).parent if Path(source).exists() else None
    base_source, base_data = _raw(base, here, depth + 1)
    _parse(base_source, base_data)  # report a base file's own errors against that file
    merged = {k: v for k, v in base_data.items() if k != "base"}
    defaults = {kind: dict(v) for kind, v in (base_data.get("defaults") or {}).items()}
    for kind, v in (data.get("defaults") or {}).items():
        defaults.setdefault(kind, {}).update(v if isinstance(v, dict) else {})
    merged.update({k: v for k, v in data.items() if k != "base"})
    if defaults:
        merged["defaults"] = defaults
    return source, merged


def _check_keys(source: str, path: str, data: dict[str, Any], allowed: tuple[str, ...],
                error: type[ValueError] = ArenaFileError) -> None:
    for key in data:
        if key not in allowed:
            where = f"{path}: " if path else ""
            raise error(f"{source}: {where}unknown key {key!r}; allowed keys: {', '.join(allowed)}")


def _mapping(source: str, path: str, value: Any, error: type[ValueError] = ArenaFileError) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise error(f"{source}: {path} must be a mapping, got {value!r}")
    return value


def _listed(source: str, path: str, value: Any) -> list[Any]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise ArenaFileError(f"{source}: {path} must be a list, got {value!r}")
    return value


def _build(source: str, path: str, cls: type, data: dict[str, Any], extra: tuple[str, ...] = ()) -> Any:
    names, required = _fields(cls)
    _check_keys(source, path, data, names + extra)
    for key in required:
        if key not in data:
            raise ArenaFileError(f"{source}: {path}.{key} is required (missing)")
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items() if k not in extra}
    try:
        return cls(**kwargs)
    except SpecError as e:
        raise ArenaFileError(f"{source}: {path}.{e.field} {e.reason}, got {e.value!r}") from e


def _parse(source: str, data: dict[str, Any]) -> ArenaSpec:
    defaults = _mapping(source, "defaults", data.get("defaults") or {})
    _check_keys(source, "defaults", defaults, tuple(k for k, _ in _KINDS.values()))
    items: dict[str, list[Any]] = {}
    for kind, (single, cls) in _KINDS.items():
        base = _mapping(source, f"defaults.{single}", defaults.get(single) or {})
        items[kind] = []
        for i, item in enumerate(_listed(source, kind, data.get(kind))):
            merged = {**base, **_mapping(source, f"{kind}[{i}]", item)}
            if kind == "pads":
                merged = _place_on_box(source, f"{kind}[{i}]", merged, items["boxes"])
            items[kind].append(_build(source, f"{kind}[{i}]", cls, merged, ("on_box",) if kind == "pads" else ()))
    lights = [_build(source, f"lights[{i}]", Light, _mapping(source, f"lights[{i}]", it))
              for i, it in enumerate(_listed(source, "lights", data.get("lights")))]
    kwargs: dict[str, Any] = {k: data[k] for k in ("name", "description", "size_m", "nets", "black_wall",
                                                   "start_position",
                                                   "start_yaw_rad", "aruco_dictionary") if k in data}
    for key, what in (("name", "the arena's name"), ("size_m", "[x, y, z] extents in m")):
        if key not in kwargs:
            raise ArenaFileError(f"{source}: {key} is required (missing): {what}")
    kwargs = {k: (tuple(v) if isinstance(v, list) else v) for k, v in kwargs.items()}
    if "lights" in data:
        kwargs["lights"] = tuple(lights)
    if "floor" in data:
        kwargs["floor"] = _build(source, "floor", FloorTexture, _mapping(source, "floor", data["floor"]))
    for key, cls in (("carrier", CarrierSpec), ("ptz", PtzSpec)):
        if data.get(key) is not None:
            kwargs[key] = _build(source, key, cls, _mapping(source, key, data[key]))
    if "net" in data:
        net = _mapping(source, "net", data["net"])
        _check_keys(source, "net", net, _NET_KEYS)
        if "rgba" in net:
            kwargs["net_rgba"] = tuple(net["rgba"]) if isinstance(net["rgba"], list) else net["rgba"]
        if "thickness_m" in net:
            kwargs["net_thickness_m"] = net["thickness_m"]
    try:
        return ArenaSpec(boxes=tuple(items["boxes"]), pads=tuple(items["pads"]), poles=tuple(items["poles"]),
                         robots=tuple(items["robots"]), wall_markers=tuple(items["wall_markers"]), **kwargs)
    except SpecError as e:
        field = {"net_rgba": "net.rgba", "net_thickness_m": "net.thickness_m"}.get(e.field, e.field)
        raise ArenaFileError(f"{source}: {field} {e.reason}, got {e.value!r}") from e
    except (TypeError, ValueError) as e:  # a value of the wrong kind that the field checks did not name
        raise ArenaFileError(f"{source}: {e}") from e


def _place_on_box(source: str, path: str, pad: dict[str, Any], boxes: list[BoxObstacle]) -> dict[str, Any]:
    """Resolve ``on_box: <box>``: the pad's z is the box height and its centre defaults to the box centre."""
    if "on_box" not in pad:
        return pad
    target = pad["on_box"]
    box = next((b for b in boxes if b.name == target), None)
    if box is None:
        raise ArenaFileError(f"{source}: {path}.on_box names no box, got {target!r}; boxes: "
                             f"{', '.join(b.name for b in boxes)}")
    out = dict(pad)
    out.setdefault("center_xy", list(box.center_xy))
    out.setdefault("z", box.height)
    return out


def builtin_base(path_or_name: str | os.PathLike[str]) -> str | None:
    """The built-in arena an arena is made from: a built-in name itself, or the end of a file's ``base`` chain
    (None: a file without a built-in base). Editions are told apart by it, never by an arena's ``name``."""
    s = os.fspath(path_or_name)
    here: Path | None = None
    for _ in range(_MAX_BASE_DEPTH + 1):
        if not looks_like_path(s):
            return s if s in builtin_arena_names() else None
        source, text = _resolve(s, here)
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as e:
            raise ArenaFileError(f"{source}: invalid YAML: {e}") from e
        base = data.get("base") if isinstance(data, dict) else None
        if not isinstance(base, str):
            return None
        here, s = Path(source).parent, base
    return None


def load_arena(path_or_name: str | os.PathLike[str]) -> ArenaSpec:
    """Load an arena from a YAML file path or a built-in name (see ``builtin_arena_names``).

    Raises:
        ArenaFileError: unknown name, unreadable file, invalid YAML, unknown key, missing or bad field; the
            message names the file, the field path and the bad value.
    """
    source, data = _raw(path_or_name, None, 0)
    return _parse(source, data)


def parse_arena(data: dict[str, Any], source: str = "<arena>") -> ArenaSpec:
    """Build an ``ArenaSpec`` from an already loaded mapping (no ``base``), errors labelled with ``source``."""
    if not isinstance(data, dict):
        raise ArenaFileError(f"{source}: the arena must be a mapping, got {type(data).__name__}")
    _check_keys(source, "", data, tuple(k for k in _TOP_KEYS if k != "base"))
    return _parse(source, data)
