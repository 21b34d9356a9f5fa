"""Simulated vehicles: airframe geometry (``core.airframe``) plus mass split, landing gear, motor lag and pack.

The thesis gives take-off weight (TOW), size, motors, propellers, battery and hover time (Tables 2.1, 2.4,
2.5, 2.7, 2.8) but no mass distribution, inertia or motor dynamics. Here the TOW is split into a central
body box (battery, boards, cameras), one mass per motor (motor + propeller + ESC + arm share) and four
landing-gear legs; MuJoCo computes the inertia from these geoms. ``VehicleSpec.layout()`` places the parts
so that the centre of mass is the body origin, as the rotor positions of ``AirframeGeometry`` assume (they
are relative to the CoM).

Vehicles are data: the five airframes are the shipped files ``uavgnc/data/vehicles/<name>.yaml`` (each
assumed number with its reason in the file's comments) and ``vehicle_spec(name)`` is a view of them. The
file ↔ ``VehicleSpec`` schema is here (``vehicle_from_mapping``, ``vehicle_to_mapping``), in the lowest
layer that needs a vehicle, so that ``sim`` reads its own built-ins; ``io.vehicle_yaml`` loads user files
through the same schema and labels its errors with the file. Schema (unknown keys are errors)::

    name: rog2                          # key; also the airframe name
    description: text                   # optional
    takeoff_mass_kg: 3.03               # TOW [kg]
    frame_size_m: [0.43, 0.30, 0.20]    # overall size of the thesis table [m] (documentation)
    hover_endurance_s: 1200.0           # hover time of the table [s] (battery calibration, planning)
    sensor_suite: rog2                  # optional (default: name): built-in sensors and cameras it carries
    body: {size_m: [x, y, z]}           # central box [m]
    motors: {mass_kg, radius_m, height_m, time_constant_s}   # one motor; τ of the thrust lag [s]
    rotors: {torque_to_thrust_m, max_thrust_n, propeller_diameter_m,
             positions: [[x, y, z, spin], ...]}  # FLU from the CoM [m], spin +1 = CCW, PX4 motor order
    gear: {top_xy_m, foot_xy_m, length_z_m, radius_m, mass_per_leg_kg, friction}
    drag_n_s_m: [cx, cy, cz]            # body-frame linear drag [N·s/m]
    battery: {cells, capacity_ah, mass_kg}   # LiPo pack (sim.battery)
    top_plate: {radius_m, mass_kg}      # optional landing plate on top (CARRIER-1)
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from typing import Any, ClassVar

import numpy as np
import yaml
from numpy.typing import NDArray

from uavgnc.core.airframe import GRAVITY_M_S2, AirframeGeometry, Rotor
from uavgnc.core.params import check_non_negative, check_positive
from uavgnc.sim.spec_checks import SpecError, _name, _number, _vector

Array = NDArray[np.float64]
_MIN_GROUND_CLEARANCE_M = 0.005  # the feet must be this far below every other part [m]


@dataclass(frozen=True)
class LandingGear:
    """Four straight legs (capsules) from the bottom of the body box down and outwards to the feet.

    Attributes:
        top_xy_m: (x, y) half-spacing of the leg tops at the body bottom [m].
        foot_xy_m: (x, y) half-spacing of the foot centres [m].
        length_z_m: vertical drop from the body bottom to the foot centres [m].
        radius_m: leg radius [m] (the foot touches the floor at foot centre − radius).
        mass_per_leg_kg: [kg].
        friction: sliding friction coefficient of the feet (rubber on carpet ≈ 0.8).
    """

    top_xy_m: tuple[float, float]
    foot_xy_m: tuple[float, float]
    length_z_m: float
    radius_m: float
    mass_per_leg_kg: float
    friction: float = 0.8

    def __post_init__(self) -> None:
        check_positive("LandingGear", length_z_m=self.length_z_m, radius_m=self.radius_m,
                       mass_per_leg_kg=self.mass_per_leg_kg, friction=self.friction)
        check_non_negative("LandingGear", top_x=self.top_xy_m[0], top_y=self.top_xy_m[1],
                           foot_x=self.foot_xy_m[0], foot_y=self.foot_xy_m[1])

    n_legs: ClassVar[int] = 4

    def legs(self, body_bottom_z_m: float) -> list[tuple[Array, Array]]:
        """(top, foot) centre points [m] of the four legs, FR, FL, RL, RR, for a body bottom at z."""
        out = []
        for sx, sy in ((1, -1), (1, 1), (-1, 1), (-1, -1)):
            top = np.array([sx * self.top_xy_m[0], sy * self.top_xy_m[1], body_bottom_z_m])
            foot = np.array([sx * self.foot_xy_m[0], sy * self.foot_xy_m[1], body_bottom_z_m - self.length_z_m])
            out.append((top, foot))
        return out


@dataclass(frozen=True)
class VehicleLayout:
    """Part placements in ``base_link`` (origin at the CoM) [m]: what ``sim.mjcf`` writes."""

    body_center: Array
    motor_centers: Array  # (n, 3)
    legs: list[tuple[Array, Array]]
    plate_center: Array | None
    foot_bottom_z: float  # lowest point of the feet; the CoM is −foot_bottom_z above a flat floor at rest


@dataclass(frozen=True)
class VehicleSpec:
    """One simulated multirotor.

    Attributes:
        name: catalogue key (``rog1``, ``rog2``, ``rog3``, ``antx``, ``carrier1``).
        geometry: rotor layout, k_m and thrust rating (``core.airframe``).
        takeoff_mass_kg: TOW [kg] (thesis tables).
        body_size_m: full (x, y, z) extents of the central body box [m].
        motor_mass_kg: one motor + propeller + ESC + arm share [kg].
        motor_radius_m, motor_height_m: motor cylinder [m].
        gear: landing gear.
        motor_time_constant_s: first-order lag τ from commanded to delivered thrust [s].
        linear_drag_n_s_m: (x, y, z) body-frame linear drag coefficients [N·s/m], F = −c ⊙ v_body.
        battery_mass_kg: part of the body mass [kg] (thesis tables; documentation only).
        hover_endurance_s: flight time at hover [s] (thesis tables; calibrates ``sim.battery``, planning).
        frame_size_m: overall size (x, y, z) from the thesis tables [m] (documentation only).
        battery_cells: LiPo cells in series of the pack (thesis tables: 4S, 3S, 6S).
        battery_capacity_ah: rated capacity of the pack [Ah] (thesis tables).
        sensor_suite: the built-in vehicle whose sensors and cameras (``sim.sensors.vehicle_sensor_config``,
            ``sim.camera_specs.vehicle_cameras``) this one carries; the built-ins carry their own.
        top_plate_radius_m: landing plate on top of the body (CARRIER-1, r_t of §5.2), 0 = none [m].
        top_plate_mass_kg: [kg], part of the TOW.
    """

    name: str
    geometry: AirframeGeometry
    takeoff_mass_kg: float
    body_size_m: tuple[float, float, float]
    motor_mass_kg: float
    motor_radius_m: float
    motor_height_m: float
    gear: LandingGear
    motor_time_constant_s: float
    linear_drag_n_s_m: tuple[float, float, float]
    battery_mass_kg: float
    hover_endurance_s: float
    frame_size_m: tuple[float, float, float]
    battery_cells: int
    battery_capacity_ah: float
    sensor_suite: str
    top_plate_radius_m: float = 0.0
    top_plate_mass_kg: float = 0.0

    def __post_init__(self) -> None:
        owner = f"VehicleSpec[{self.name}]"
        if isinstance(self.battery_cells, bool) or not isinstance(self.battery_cells, int) or self.battery_cells < 1:
            raise SpecError(owner, "battery.cells", "must be an integer >= 1", self.battery_cells)
        check_positive(owner, battery_capacity_ah=self.battery_capacity_ah)
        check_positive(owner, takeoff_mass_kg=self.takeoff_mass_kg, motor_mass_kg=self.motor_mass_kg,
                       motor_radius_m=self.motor_radius_m, motor_height_m=self.motor_height_m,
                       motor_time_constant_s=self.motor_time_constant_s, hover_endurance_s=self.hover_endurance_s,
                       **{f"body_size_m[{i}]": v for i, v in enumerate(self.body_size_m)})
        check_non_negative(owner, top_plate_radius_m=self.top_plate_radius_m, top_plate_mass_kg=self.top_plate_mass_kg,
                           **{f"linear_drag_n_s_m[{i}]": v for i, v in enumerate(self.linear_drag_n_s_m)})
        if self.body_mass_kg <= 0.1 * self.takeoff_mass_kg:
            parts = self.takeoff_mass_kg - self.body_mass_kg
            raise SpecError(owner, "takeoff_mass_kg", f"must leave more than 10 % to the body (motors, gear and "
                            f"plate weigh {parts:.3f} kg)", self.takeoff_mass_kg)
        if self.hover_thrust_fraction >= 0.9:
            raise SpecError(owner, "takeoff_mass_kg", f"needs {self.hover_thrust_fraction:.0%} of the rotors' "
                            f"{self.geometry.max_total_thrust_n:g} N to hover (at most 90 %)", self.takeoff_mass_kg)
        lay = self.layout()
        others = [lay.body_center[2] - self.body_size_m[2] / 2,
                  *(lay.motor_centers[:, 2] - self.motor_height_m / 2), *(r.z_m for r in self.geometry.rotors)]
        if lay.foot_bottom_z > min(others) - _MIN_GROUND_CLEARANCE_M:
            raise SpecError(owner, "gear.length_z_m", f"puts the feet (z = {lay.foot_bottom_z:.3f} m) less than "
                            f"{_MIN_GROUND_CLEARANCE_M} m below every other part (lowest at {min(others):.3f} m)",
                            self.gear.length_z_m)

    @property
    def n_rotors(self) -> int:
        return self.geometry.n_rotors

    @property
    def gear_mass_kg(self) -> float:
        return self.gear.n_legs * self.gear.mass_per_leg_kg

    @property
    def body_mass_kg(self) -> float:
        """TOW minus motors, gear and plate [kg]: the central box (battery, boards, cameras, frame)."""
        return self.takeoff_mass_kg - self.n_rotors * self.motor_mass_kg - self.gear_mass_kg - self.top_plate_mass_kg

    @property
    def hover_thrust_per_rotor_n(self) -> float:
        return self.takeoff_mass_kg * GRAVITY_M_S2 / self.n_rotors

    @property
    def hover_thrust_fraction(self) -> float:
        """Normalised command ∈ (0, 1) that holds hover (every rotor equal)."""
        return self.hover_thrust_per_rotor_n / self.geometry.max_thrust_per_rotor_n

    def motor_center_offsets(self) -> Array:
        """Motor cylinder centres [m]: below the propeller above the arms, above it for lower coaxial rotors."""
        h = self.motor_height_m / 2
        return np.array([[r.x_m, r.y_m, r.z_m - h if r.z_m >= 0 else r.z_m + h] for r in self.geometry.rotors])

    def layout(self) -> VehicleLayout:
        """Place body box, legs and plate (one rigid group) so that the total CoM is at the origin."""
        motors = self.motor_center_offsets()
        bz = self.body_size_m[2] / 2
        legs0 = self.gear.legs(-bz)
        plate_z = bz + 0.02  # plate on 20 mm standoffs above the body top
        m_hull = self.body_mass_kg + self.gear_mass_kg + self.top_plate_mass_kg
        c_hull = (sum(self.gear.mass_per_leg_kg * (t + f) / 2 for t, f in legs0)
                  + self.top_plate_mass_kg * np.array([0.0, 0.0, plate_z])) / m_hull
        shift = -(m_hull * c_hull + self.motor_mass_kg * motors.sum(axis=0)) / m_hull
        legs = [(t + shift, f + shift) for t, f in legs0]
        plate = np.array([0.0, 0.0, plate_z]) + shift if self.top_plate_radius_m > 0 else None
        foot_bottom = min(f[2] for _, f in legs) - self.gear.radius_m
        return VehicleLayout(shift.copy(), motors, legs, plate, float(foot_bottom))


# --- the vehicle file schema (see the module docstring) ---------------------------------------------------------

_KEYS: dict[str, tuple[str, ...]] = {
    "": ("name", "description", "takeoff_mass_kg", "frame_size_m", "hover_endurance_s", "sensor_suite", "body",
         "motors", "rotors", "gear", "drag_n_s_m", "battery", "top_plate"),
    "body": ("size_m",),
    "motors": ("mass_kg", "radius_m", "height_m", "time_constant_s"),
    "rotors": ("torque_to_thrust_m", "max_thrust_n", "propeller_diameter_m", "positions"),
    "gear": ("top_xy_m", "foot_xy_m", "length_z_m", "radius_m", "mass_per_leg_kg", "friction"),
    "battery": ("cells", "capacity_ah", "mass_kg"),
    "top_plate": ("radius_m", "mass_kg"),
}
_OPTIONAL = {"description", "sensor_suite", "top_plate"}
_OWNER = "vehicle"


def _section(data: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    """``data[key]`` checked to be a mapping with exactly the schema's keys (path ``key`` in errors)."""
    value = data[key] if key else data
    if not isinstance(value, Mapping):
        raise SpecError(_OWNER, key or "(top level)", "must be a mapping", value)
    allowed = _KEYS[key]
    for k in value:
        if k not in allowed:
            raise SpecError(_OWNER, f"{key}.{k}" if key else str(k), f"is not a vehicle field (allowed: "
                            f"{', '.join(allowed)})", value[k])
    for k in allowed:
        if k not in value and not (not key and k in _OPTIONAL):
            raise SpecError(_OWNER, f"{key}.{k}" if key else k, "is required", None)
    return value


def _rotor(i: int, v: Any) -> Rotor:
    path = f"rotors.positions[{i}]"
    if isinstance(v, (str, bytes)) or not hasattr(v, "__len__") or len(v) != 4:
        raise SpecError(_OWNER, path, "must be [x, y, z, spin] ([m] FLU from the CoM, spin +1 CCW or -1 CW)", v)
    x, y, z = _vector(_OWNER, path, v[:3], 3)
    if v[3] not in (-1, 1) or isinstance(v[3], bool):
        raise SpecError(_OWNER, f"{path}[3]", "(the spin) must be +1 (CCW) or -1 (CW)", v[3])
    return Rotor(x, y, z, int(v[3]))


def vehicle_from_mapping(data: Mapping[str, Any]) -> VehicleSpec:
    """The ``VehicleSpec`` of a vehicle-file mapping (schema: module docstring).

    Raises:
        SpecError: unknown or missing key, bad value; ``.field`` is the path in the file (``motors.mass_kg``,
            ``rotors.positions[3]``) and ``.value`` the offending value.
    """
    top = _section(data, "")
    name = _name(_OWNER, top["name"])
    body, motors, rotors, gear, battery = (_section(top, k) for k in ("body", "motors", "rotors", "gear", "battery"))
    plate = _section(top, "top_plate") if top.get("top_plate") is not None else {"radius_m": 0.0, "mass_kg": 0.0}
    suite = top.get("sensor_suite", name)
    if suite != name and suite not in vehicle_names():
        raise SpecError(_OWNER, "sensor_suite", f"must name a built-in vehicle ({', '.join(vehicle_names())})", suite)
    if "description" in top and not isinstance(top["description"], str):
        raise SpecError(_OWNER, "description", "must be text", top["description"])
    positions = rotors["positions"]
    if not isinstance(positions, list) or len(positions) < 4:
        raise SpecError(_OWNER, "rotors.positions", "must be a list of at least 4 [x, y, z, spin]", positions)

    def pos(section: str, m: Mapping[str, Any], key: str) -> float:
        return _number(_OWNER, f"{section}.{key}", m[key], gt=0.0)

    cells = battery["cells"]
    if isinstance(cells, bool) or not isinstance(cells, int) or cells < 1:
        raise SpecError(_OWNER, "battery.cells", "must be an integer >= 1", cells)
    geometry = AirframeGeometry(name, tuple(_rotor(i, r) for i, r in enumerate(positions)),
                                pos("rotors", rotors, "torque_to_thrust_m"), pos("rotors", rotors, "max_thrust_n"),
                                pos("rotors", rotors, "propeller_diameter_m"))
    legs = LandingGear(_vector(_OWNER, "gear.top_xy_m", gear["top_xy_m"], 2, ge=0.0),  # type: ignore[arg-type]
                       _vector(_OWNER, "gear.foot_xy_m", gear["foot_xy_m"], 2, ge=0.0),  # type: ignore[arg-type]
                       pos("gear", gear, "length_z_m"), pos("gear", gear, "radius_m"),
                       pos("gear", gear, "mass_per_leg_kg"), pos("gear", gear, "friction"))
    return VehicleSpec(
        name=name, geometry=geometry,
        takeoff_mass_kg=_number(_OWNER, "takeoff_mass_kg", top["takeoff_mass_kg"], gt=0.0),
        body_size_m=_vector(_OWNER, "body.size_m", body["size_m"], 3, gt=0.0),  # type: ignore[arg-type]
        motor_mass_kg=pos("motors", motors, "mass_kg"), motor_radius_m=pos("motors", motors, "radius_m"),
        motor_height_m=pos("motors", motors, "height_m"), gear=legs,
        motor_time_constant_s=pos("motors", motors, "time_constant_s"),
        linear_drag_n_s_m=_vector(_OWNER, "drag_n_s_m", top["drag_n_s_m"], 3, ge=0.0),  # type: ignore[arg-type]
        battery_mass_kg=pos("battery", battery, "mass_kg"),
        hover_endurance_s=_number(_OWNER, "hover_endurance_s", top["hover_endurance_s"], gt=0.0),
        frame_size_m=_vector(_OWNER, "frame_size_m", top["frame_size_m"], 3, gt=0.0),  # type: ignore[arg-type]
        battery_cells=cells, battery_capacity_ah=pos("battery", battery, "capacity_ah"), sensor_suite=suite,
        top_plate_radius_m=_number(_OWNER, "top_plate.radius_m", plate["radius_m"], ge=0.0),
        top_plate_mass_kg=_number(_OWNER, "top_plate.mass_kg", plate["mass_kg"], ge=0.0),
    )


def vehicle_to_mapping(spec: VehicleSpec, description: str | None = None) -> dict[str, Any]:
    """The vehicle-file mapping of ``spec`` (inverse of ``vehicle_from_mapping``; floats kept exactly)."""
    g, gear = spec.geometry, spec.gear
    out: dict[str, Any] = {"name": spec.name}
    if description:
        out["description"] = description
    out.update({
        "takeoff_mass_kg": spec.takeoff_mass_kg,
        "frame_size_m": list(spec.frame_size_m),
        "hover_endurance_s": spec.hover_endurance_s,
        "sensor_suite": spec.sensor_suite,
        "body": {"size_m": list(spec.body_size_m)},
        "motors": {"mass_kg": spec.motor_mass_kg, "radius_m": spec.motor_radius_m, "height_m": spec.motor_height_m,
                   "time_constant_s": spec.motor_time_constant_s},
        "rotors": {"torque_to_thrust_m": g.torque_to_thrust_m, "max_thrust_n": g.max_thrust_per_rotor_n,
                   "propeller_diameter_m": g.propeller_diameter_m,
                   "positions": [[r.x_m, r.y_m, r.z_m, r.spin] for r in g.rotors]},
        "gear": {"top_xy_m": list(gear.top_xy_m), "foot_xy_m": list(gear.foot_xy_m), "length_z_m": gear.length_z_m,
                 "radius_m": gear.radius_m, "mass_per_leg_kg": gear.mass_per_leg_kg, "friction": gear.friction},
        "drag_n_s_m": list(spec.linear_drag_n_s_m),
        "battery": {"cells": spec.battery_cells, "capacity_ah": spec.battery_capacity_ah,
                    "mass_kg": spec.battery_mass_kg},
    })
    if spec.top_plate_radius_m > 0 or spec.top_plate_mass_kg > 0:
        out["top_plate"] = {"radius_m": spec.top_plate_radius_m, "mass_kg": spec.top_plate_mass_kg}
    return out


# --- the built-in vehicles: a view of the shipped files ----------------------------------------------------------

def builtin_vehicle_text(name: str) -> str:
    """The text of the shipped file ``uavgnc/data/vehicles/<name>.yaml``; ``KeyError`` naming the choices."""
    entry = resources.files("uavgnc") / "data" / "vehicles" / f"{name}.yaml"
    if not isinstance(name, str) or "/" in name or not entry.is_file():
        raise KeyError(f"unknown vehicle {name!r}; choose one of {', '.join(vehicle_names())}")
    return entry.read_text(encoding="utf-8")


@functools.cache
def vehicle_names() -> tuple[str, ...]:
    """Keys of the built-in vehicles: the shipped files, in the thesis' table order (Tables 2.1–2.8)."""
    folder = resources.files("uavgnc") / "data" / "vehicles"
    names = [p.name[: -len(".yaml")] for p in folder.iterdir() if p.name.endswith(".yaml")]
    order = ("rog1", "rog2", "rog3", "antx", "carrier1")
    return tuple(sorted(names, key=lambda n: (order.index(n) if n in order else math.inf, n)))


@functools.cache
def vehicle_spec(name: str) -> VehicleSpec:
    """The built-in vehicle ``name`` (its shipped file); raises ``KeyError`` naming the valid choices.

    Cached: the shipped files are package data, and the spec is frozen."""
    spec = vehicle_from_mapping(yaml.safe_load(builtin_vehicle_text(name)))
    if spec.name != name:
        raise SpecError(f"uavgnc/data/vehicles/{name}.yaml", "name", f"must be the file's name {name!r}", spec.name)
    return spec
