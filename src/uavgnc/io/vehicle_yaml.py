"""Vehicle files: YAML ↔ ``uavgnc.sim.vehicles.VehicleSpec``, with errors that name the file, the field and the value.

A vehicle file holds what ``VehicleSpec`` holds: take-off mass, body and rotor geometry, the rotors' thrust
rating and torque-to-thrust ratio, the motor time constant τ, landing gear, drag, the LiPo pack and the hover
time of the thesis tables, and the built-in sensor suite it carries (schema: ``uavgnc.sim.vehicles``). The
five airframes of Tables 2.1–2.8 are shipped files (``uavgnc/data/vehicles``, ``list_vehicles()``);
``uavgnc vehicle show rog2 > my.yaml`` gives an editable copy and ``--vehicle my.yaml`` flies it.

Where the schema lives: DESIGN.md's layers forbid ``sim`` to import ``io``, and ``sim`` needs the built-in
vehicles (cameras, the carrier actor), so the mapping ↔ spec schema is ``sim.vehicles.vehicle_from_mapping``
and ``sim.vehicles.vehicle_spec(name)`` is a view of the shipped files. This module adds what a user file
needs on top: a name or a path, YAML syntax errors, and the file's name in every message. It reuses the
arena files' helpers (``arena_yaml``: a value ending in ``.yaml``/``.yml`` or holding a path separator is a
path, read with the same error wording; the mapping check) and the arena specs' ``SpecError`` (field path,
reason, value).

Controller gains are not in the file: the flight controller's gains are in acceleration units and the same for
every airframe (``fcu.control.position``: the mass only turns the specific thrust into newtons), so a vehicle
has none of its own.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import yaml

from uavgnc.io.arena_yaml import _mapping
from uavgnc.io.named_files import read_named
from uavgnc.sim.spec_checks import SpecError
from uavgnc.sim.vehicles import (
    VehicleSpec,
    vehicle_from_mapping,
    vehicle_names,
    vehicle_to_mapping,
)


class VehicleFileError(ValueError):
    """A bad vehicle file: the message names the file, the field path (e.g. ``motors.mass_kg``) and the value."""


def list_vehicles() -> tuple[str, ...]:
    """Names of the built-in vehicle files (``rog1``, ``rog2``, ``rog3``, ``antx``, ``carrier1``)."""
    return vehicle_names()


def _source(name_or_path: str | os.PathLike[str]) -> tuple[str, str]:
    """(label, text) of a vehicle given as a built-in name or a file path."""
    return read_named(name_or_path, "vehicles", "vehicle", VehicleFileError, choices=vehicle_names())


def parse_vehicle(data: Any, source: str = "<vehicle>") -> VehicleSpec:
    """The ``VehicleSpec`` of an already loaded mapping; errors labelled with ``source``."""
    try:
        return vehicle_from_mapping(data)
    except SpecError as e:
        value = "(missing)" if e.value is None and e.reason == "is required" else repr(e.value)
        raise VehicleFileError(f"{source}: {e.field} {e.reason}, got {value}") from None
    except ValueError as e:  # a dataclass's own check (e.g. a rotor layout) names its owner and field
        raise VehicleFileError(f"{source}: {e}") from None


def load_vehicle(name_or_path: str | os.PathLike[str]) -> VehicleSpec:
    """Load a vehicle from a built-in name (``list_vehicles()``) or a YAML file path.

    Raises:
        VehicleFileError: unknown name, unreadable file, invalid YAML, unknown or missing key, bad value; the
            message names the file, the field path and the bad value.
    """
    source, text = _source(name_or_path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise VehicleFileError(f"{source}: invalid YAML: {e}") from None
    return parse_vehicle(_mapping(source, "the file (vehicle fields)", data, VehicleFileError), source)


def dump_vehicle(spec: VehicleSpec, path: str | os.PathLike[str] | None = None, description: str | None = None) -> str:
    """The vehicle file of ``spec`` as YAML text (floats exactly: ``load`` gives ``spec`` back); also written
    to ``path`` if given."""
    text = yaml.safe_dump(vehicle_to_mapping(spec, description), sort_keys=False, default_flow_style=None,
                          allow_unicode=True, width=110)
    if path is not None:
        Path(path).write_text(text, encoding="utf-8")
    return text

