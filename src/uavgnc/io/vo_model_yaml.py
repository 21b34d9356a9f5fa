"""``vo_model.yaml``: a VO error model (``core.vo_model``) as a file, with the units in its keys.

Written by ``uavgnc vo-model ... --out DIR``; read by ``uavgnc sim ... --vo-model FILE`` and by scenarios (the
simulated ZED and the companion filters alike)::

    source: "vo-model fit of est.tum against gt.tum (ml)"
    axes:                       # every axis needs all four coefficients
      x: {n_m_sqrt_s: 2.06e-4, k_m_per_sqrt_s: 9.27e-3, q_b_m2_per_s: 1.27e-6, t_b_s: 25.06}
      y: {...}
      z: {...}
    yaw:                        # optional: heading drift (defaults Fig. 4.7)
      rate_sigma_rad_s: 8.7e-5
      random_walk_rad_sqrt_s: 1.0e-3
    conditions:                 # optional: K's growth with speed and altitude (§3.5.4); defaults Table 3.2
      enabled: true
      speed_levels_m_s: [0.2, 0.6]
      altitude_levels_m: [1.0, 2.0]
      speed_gain: 1.895
      altitude_gain: 1.153

Every error names the file, the key and the value.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import yaml

from uavgnc.core.text_files import TextFileError, number_of_text, read_text
from uavgnc.core.vo_model import AxisErrorModel, ConditionScaling, VoErrorModel, YawDriftModel

_AXIS_KEYS = tuple(f.name for f in dataclasses.fields(AxisErrorModel))
_CONDITION_KEYS = tuple(f.name for f in dataclasses.fields(ConditionScaling))
_YAW_KEYS = tuple(f.name for f in dataclasses.fields(YawDriftModel))
_TOP_KEYS = ("source", "axes", "yaw", "conditions")


class VoModelFileError(ValueError):
    """A VO model file that cannot be used (the message names the file, the key and the value)."""


def _check_keys(source: str, where: str, data: dict[str, Any], allowed: tuple[str, ...]) -> None:
    for key in data:
        if key not in allowed:
            raise VoModelFileError(f"{source}: unknown key {where}{key!r}; allowed: {', '.join(allowed)}")


def _mapping(source: str, where: str, value: Any) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise VoModelFileError(f"{source}: {where} must be a mapping, got {value!r}")
    return value


def _build(source: str, where: str, cls: type, data: dict[str, Any], required: tuple[str, ...]) -> Any:
    for key in required:
        if key not in data:
            raise VoModelFileError(f"{source}: {where}.{key} is required (missing)")
    values = {k: (tuple(number_of_text(x) for x in v) if isinstance(v, list) else number_of_text(v))
              for k, v in data.items()}
    for key, v in values.items():
        if isinstance(v, bool) and key != "enabled":
            raise VoModelFileError(f"{source}: {where}.{key} must be a number, got {v!r}")
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise VoModelFileError(f"{source}: {where}: {exc}") from None


def parse_vo_model(data: Any, source: str = "<vo model>") -> VoErrorModel:
    """A :class:`VoErrorModel` from the mapping of a model file; :class:`VoModelFileError` naming the key."""
    data = _mapping(source, "the file", data)
    _check_keys(source, "", data, _TOP_KEYS)
    if "axes" not in data:
        raise VoModelFileError(f"{source}: axes is required (missing): x, y and z, each with {', '.join(_AXIS_KEYS)}")
    axes = _mapping(source, "axes", data["axes"])
    _check_keys(source, "axes.", axes, ("x", "y", "z"))
    built = {}
    for name in ("x", "y", "z"):
        if name not in axes:
            raise VoModelFileError(f"{source}: axes.{name} is required (missing): every axis needs "
                                   f"{', '.join(_AXIS_KEYS)}")
        axis = _mapping(source, f"axes.{name}", axes[name])
        _check_keys(source, f"axes.{name}.", axis, _AXIS_KEYS)
        built[name] = _build(source, f"axes.{name}", AxisErrorModel, axis, _AXIS_KEYS)
    yaw = YawDriftModel()
    if data.get("yaw") is not None:
        y = _mapping(source, "yaw", data["yaw"])
        _check_keys(source, "yaw.", y, _YAW_KEYS)
        yaw = _build(source, "yaw", YawDriftModel, y, ())
    conditions = ConditionScaling()
    if data.get("conditions") is not None:
        c = _mapping(source, "conditions", data["conditions"])
        _check_keys(source, "conditions.", c, _CONDITION_KEYS)
        conditions = _build(source, "conditions", ConditionScaling, c, ())
    src = data.get("source", f"file {source}")
    if not isinstance(src, str):
        raise VoModelFileError(f"{source}: source must be text, got {src!r}")
    return VoErrorModel(yaw=yaw, conditions=conditions, source=src, **built)


def load_vo_model(path: str | os.PathLike[str]) -> VoErrorModel:
    """Read a ``vo_model.yaml``; :class:`VoModelFileError` naming the file, the key and the value."""
    p = Path(path)
    try:
        text = read_text(p, "VO model file")
    except TextFileError as exc:
        raise VoModelFileError(str(exc)) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise VoModelFileError(f"{p}: invalid YAML: {str(exc).splitlines()[0]}") from None
    return parse_vo_model(data, str(p))


def vo_model_dict(model: VoErrorModel) -> dict[str, Any]:
    """The mapping of a model file (what :func:`parse_vo_model` reads back to an equal model)."""
    axes = {name: {k: float(getattr(a, k)) for k in _AXIS_KEYS} for name, a in zip("xyz", model.axes, strict=True)}
    c = model.conditions
    conditions = {k: (list(getattr(c, k)) if isinstance(getattr(c, k), tuple) else getattr(c, k))
                  for k in _CONDITION_KEYS}
    yaw = {k: float(getattr(model.yaw, k)) for k in _YAW_KEYS}
    return {"source": model.source, "axes": axes, "yaw": yaw, "conditions": conditions}


def vo_model_text(model: VoErrorModel) -> str:
    """The YAML text of ``model`` (what :func:`load_vo_model` reads back to an equal model)."""
    header = ("# VO position-error model, thesis eq. 3.45-3.47 per axis: N [m sqrt(s)] white output noise,\n"
              "# K [m/sqrt(s)] random walk, Q_B [m^2/s] and T_B [s] Gauss-Markov; K grows with speed and altitude\n"
              "# as `conditions` says (Table 3.2). Use it with `uavgnc sim ... --vo-model FILE`.\n")
    return header + yaml.safe_dump(vo_model_dict(model), sort_keys=False, default_flow_style=None, width=120,
                                   allow_unicode=True)


def write_vo_model(model: VoErrorModel, path: str | os.PathLike[str]) -> Path:
    """Write ``model`` to ``path`` (see :func:`vo_model_text`); returns the path."""
    p = Path(path)
    p.write_text(vo_model_text(model), encoding="utf-8")
    return p
