"""Scenario files: YAML → ``uavgnc.harness.scenario_run.Scenario``, with errors that name the file, the field and
the value (``ScenarioFileError``).

Schema (only ``name`` and ``arena`` are required; every other key has the default of its parameter object, and
unknown keys are errors)::

    name: ldc2022-localization
    description: text
    arena: ldc2022                # a built-in arena name or an arena file (relative to this file)
    vehicle: rog3                 # rog1 | rog2 | rog3 | antx | carrier1
    sensors: {perception: fast, rendered_cameras: null, detectors: [markers], vo_drift_scale: 1.0,
              black_wall: null, point_cloud_rate_hz: 2.0}
    estimator: {name: ekf2, height_source: ev}
    localization:                 # method + any field of its filter's parameters
      method: hybrid              # marker_map (MarkerLocalizerParams) | ekf_slam (EkfSlamParams)
                                  # | hybrid (HybridLocalizerParams, nested: amcl, scan)
      gate_probability: 0.95
    mission:                      # program + any field of its parameters (nested mappings for nested objects)
      program: localization       # localization (LocalizationFlight) | ldc2021 (Ldc2021Rounds)
      duration_s: 240
      tour: {altitude_m: 1.5}
    referee: localization         # localization | ldc2021 (the one of the program)
    seeds: {base: 0}              # components draw streams keyed by their names (core.rng.component_rng)

A field left out keeps its default; for the localization's filter that default is derived from the flight
(``harness.scenario_run.default_localization_params``). ``dump_scenario`` writes only what differs from the
defaults, so ``load_scenario`` of its output gives the same ``Scenario``. Built-in files live in
``uavgnc/data/scenarios`` (``list_scenarios``); ``uavgnc scenario show NAME > my.yaml`` copies one.
"""

from __future__ import annotations

import dataclasses
import os
import types
import typing
from pathlib import Path
from typing import Any

import yaml

from uavgnc.core.vo_model import VoErrorModel
from uavgnc.harness.scenario_run import (
    PROGRAMS,
    REFEREES,
    EstimatorChoice,
    LocalizationChoice,
    MissionChoice,
    Scenario,
    SeedChoice,
    SensorsChoice,
    default_localization_params,
)
from uavgnc.io.arena_yaml import ArenaFileError, _check_keys, _mapping, load_arena
from uavgnc.io.named_files import builtin_names, looks_like_path, read_named
from uavgnc.io.vo_model_yaml import VoModelFileError, load_vo_model, parse_vo_model, vo_model_dict
from uavgnc.sim.spec_checks import SpecError

__all__ = ["Scenario", "ScenarioFileError", "dump_scenario", "list_scenarios", "load_scenario",
           "localization_scenario_for_arena", "parse_scenario", "scenario_text"]

_TOP_KEYS = ("name", "description", "arena", "vehicle", "sensors", "estimator", "localization", "mission",
             "referee", "seeds")
_SECTIONS: dict[str, type] = {"sensors": SensorsChoice, "estimator": EstimatorChoice, "seeds": SeedChoice}


class ScenarioFileError(ValueError):
    """A bad scenario file: the message names the file, the field path (e.g. ``mission.tour.altitude_m``) and the
    value."""


def list_scenarios() -> tuple[str, ...]:
    """Names of the built-in scenario files."""
    return builtin_names("scenarios")


def scenario_text(name_or_path: str | os.PathLike[str]) -> tuple[str, str]:
    """(source label, YAML text) of a scenario given as a file path or a built-in name."""
    return read_named(name_or_path, "scenarios", "scenario", ScenarioFileError)


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """Load and validate a scenario from a YAML file path or a built-in name (``list_scenarios``).

    Raises:
        ScenarioFileError: unknown name, unreadable file, invalid YAML, unknown key, missing or bad field, bad
            arena; the message names the file, the field path and the bad value.
    """
    source, text = scenario_text(name_or_path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise ScenarioFileError(f"{source}: invalid YAML: {e}") from e
    is_file = looks_like_path(os.fspath(name_or_path))
    return parse_scenario(data, source, Path(source).parent if is_file else None)


def _hint_args(hint: Any) -> tuple[Any, ...]:
    return typing.get_args(hint)


def _convert(source: str, path: str, hint: Any, current: Any, v: Any) -> Any:
    """``v`` from the file as a value of type ``hint`` (``current``: the value it replaces, for nested objects)."""
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in _hint_args(hint) if a is not type(None)]
        if v is None:
            if len(options) < len(_hint_args(hint)):
                return None
            raise ScenarioFileError(f"{source}: {path} must not be null")
        if len(options) == 1:
            return _convert(source, path, options[0], current, v)
        return v
    if v is None:
        raise ScenarioFileError(f"{source}: {path} must not be null")
    if dataclasses.is_dataclass(hint):
        base = current if isinstance(current, hint) else hint()
        return _override(source, path, base, _mapping(source, path, v, ScenarioFileError))
    if origin is tuple:
        if not isinstance(v, list | tuple):
            raise ScenarioFileError(f"{source}: {path} must be a list, got {v!r}")
        args = _hint_args(hint)
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(source, f"{path}[{i}]", args[0], None, x) for i, x in enumerate(v))
        if len(v) != len(args):
            raise ScenarioFileError(f"{source}: {path} must have {len(args)} items, got {v!r}")
        return tuple(_convert(source, f"{path}[{i}]", a, None, x) for i, (a, x) in enumerate(zip(args, v, strict=True)))
    if hint is bool and not isinstance(v, bool):
        raise ScenarioFileError(f"{source}: {path} must be true or false, got {v!r}")
    if hint is int and (isinstance(v, bool) or not isinstance(v, int)):
        raise ScenarioFileError(f"{source}: {path} must be an integer, got {v!r}")
    if hint is float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ScenarioFileError(f"{source}: {path} must be a number, got {v!r}")
        return float(v)
    if hint is str and not isinstance(v, str):
        raise ScenarioFileError(f"{source}: {path} must be a string, got {v!r}")
    return v


def _override(source: str, path: str, base: Any, data: dict[str, Any], skip: tuple[str, ...] = ()) -> Any:
    """``base`` (a parameter dataclass) with the fields of ``data`` replaced, validated by the class itself."""
    cls = type(base)
    names = tuple(f.name for f in dataclasses.fields(cls) if f.init)
    _check_keys(source, path, {k: v for k, v in data.items() if k not in skip}, names, ScenarioFileError)
    hints = typing.get_type_hints(cls)
    changes = {k: _convert(source, f"{path}.{k}" if path else k, hints[k], getattr(base, k), v)
               for k, v in data.items() if k not in skip}
    try:
        return dataclasses.replace(base, **changes)
    except SpecError as e:
        raise ScenarioFileError(f"{source}: {e.field} {e.reason}, got {e.value!r}") from e
    except (ValueError, TypeError) as e:
        raise ScenarioFileError(f"{source}: {path or 'scenario'}: {e}") from e


def _resolve_arena(source: str, arena: Any, relative_to: Path | None) -> str:
    if not isinstance(arena, str) or not arena:
        raise ScenarioFileError(f"{source}: arena must be a built-in arena name or a file path, got {arena!r}")
    if looks_like_path(arena) and relative_to is not None and not Path(arena).is_absolute():
        arena = str(relative_to / arena)
    try:
        load_arena(arena)
    except ArenaFileError as e:
        raise ScenarioFileError(f"{source}: arena {arena!r}: {e}") from e
    return arena


def _vo_model(source: str, value: Any, relative_to: Path | None) -> VoErrorModel | None:
    """``sensors.vo_model``: a ``vo_model.yaml`` path (relative to the scenario file) or the model inline."""
    if value is None:
        return None
    if isinstance(value, str):
        path = Path(value)
        if relative_to is not None and not path.is_absolute():
            path = relative_to / path
        try:
            return load_vo_model(path)
        except VoModelFileError as e:
            raise ScenarioFileError(f"{source}: sensors.vo_model: {e}") from None
    try:
        return parse_vo_model(value, f"{source}: sensors.vo_model")
    except VoModelFileError as e:
        raise ScenarioFileError(str(e)) from None


def parse_scenario(data: Any, source: str = "<scenario>", relative_to: Path | None = None) -> Scenario:
    """Build a ``Scenario`` from an already loaded mapping; ``relative_to``: where relative arena paths start."""
    data = _mapping(source, "the file", data, ScenarioFileError)
    _check_keys(source, "", data, _TOP_KEYS, ScenarioFileError)
    for key in ("name", "arena"):
        if key not in data:
            raise ScenarioFileError(f"{source}: {key} is required (missing)")
    kwargs: dict[str, Any] = {k: data[k] for k in ("name", "description", "vehicle", "referee") if k in data}
    for key in ("name", "description", "vehicle", "referee"):
        if key in kwargs and not isinstance(kwargs[key], str):
            raise ScenarioFileError(f"{source}: {key} must be a string, got {kwargs[key]!r}")
    kwargs["arena"] = _resolve_arena(source, data["arena"], relative_to)
    for key, cls in _SECTIONS.items():
        if key in data:
            section = dict(_mapping(source, key, data[key], ScenarioFileError))
            vo_model = _vo_model(source, section.pop("vo_model", None), relative_to) if key == "sensors" else None
            kwargs[key] = _override(source, key, cls(), section)
            if vo_model is not None:
                kwargs[key] = dataclasses.replace(kwargs[key], vo_model=vo_model)
    mission = _mapping(source, "mission", data.get("mission", {}), ScenarioFileError)
    program = mission.get("program", MissionChoice().program)
    if program not in PROGRAMS:
        raise ScenarioFileError(f"{source}: mission.program must be one of {', '.join(PROGRAMS)}, got {program!r}")
    params = _override(source, "mission", PROGRAMS[program](), mission, skip=("program",))
    loc = _mapping(source, "localization", data.get("localization", {}), ScenarioFileError)
    method = loc.get("method", LocalizationChoice().method)
    try:
        kwargs["mission"] = MissionChoice(program, params)
        kwargs.setdefault("referee", REFEREES[program])
        scenario = Scenario(localization=LocalizationChoice(method), **kwargs)
    except SpecError as e:
        raise ScenarioFileError(f"{source}: {e.field} {e.reason}, got {e.value!r}") from e
    if set(loc) - {"method"}:
        base = default_localization_params(scenario)
        tuned = _override(source, "localization", base, loc, skip=("method",))
        if tuned != base:
            try:
                scenario = dataclasses.replace(scenario, localization=LocalizationChoice(method, tuned))
            except SpecError as e:
                raise ScenarioFileError(f"{source}: {e.field} {e.reason}, got {e.value!r}") from e
    return scenario


def _plain(v: Any) -> Any:
    """A value as YAML writes it: tuples as lists, nested objects as mappings."""
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, tuple | list):
        return [_plain(x) for x in v]
    return v


def _diff(value: Any, default: Any) -> dict[str, Any]:
    """The fields of ``value`` that differ from ``default`` (same dataclass), nested objects as their own diff."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(value):
        if not f.init:
            continue
        v, d = getattr(value, f.name), getattr(default, f.name)
        if v == d:
            continue
        if dataclasses.is_dataclass(v) and type(v) is type(d):
            out[f.name] = _diff(v, d)
        else:
            out[f.name] = _plain(v)
    return out


def dump_scenario(s: Scenario) -> str:
    """The YAML text of ``s``: what differs from the defaults (``load_scenario`` of it gives ``s`` back)."""
    out: dict[str, Any] = {"name": s.name}
    if s.description:
        out["description"] = s.description
    out.update(arena=s.arena, vehicle=s.vehicle)
    for key, cls in (("sensors", SensorsChoice), ("estimator", EstimatorChoice)):
        if diff := _diff(getattr(s, key), cls()):
            out[key] = diff
    if s.sensors.vo_model is not None:  # inline, in the vo_model.yaml layout
        out["sensors"]["vo_model"] = vo_model_dict(s.sensors.vo_model)
    loc: dict[str, Any] = {"method": s.localization.method}
    if s.localization.params is not None:
        loc.update(_diff(s.localization.params, default_localization_params(
            dataclasses.replace(s, localization=LocalizationChoice(s.localization.method)))))
    out["localization"] = loc
    out["mission"] = {"program": s.mission.program, **_diff(s.mission.params, PROGRAMS[s.mission.program]())}
    out["referee"] = s.referee
    out["seeds"] = {"base": s.seeds.base}
    return yaml.safe_dump(out, sort_keys=False, allow_unicode=True, default_flow_style=None, width=110)


def localization_scenario_for_arena(arena: str) -> str | None:
    """The built-in ``localization`` scenario that flies the built-in arena ``arena`` (None: there is none)."""
    for name in list_scenarios():
        s = load_scenario(name)
        if s.arena == arena and s.mission.program == "localization":
            return name
    return None
