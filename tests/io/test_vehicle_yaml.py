"""Vehicle files (io.vehicle_yaml): the shipped airframes against the thesis tables, round trips, errors that
name the file, field and value, and a user-modified file flying in the closed loop."""

import mujoco
import numpy as np
import pytest

from uavgnc.core.airframe import GRAVITY_M_S2, airframe_geometry
from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.harness.sensing import SensingParams
from uavgnc.io.arena_yaml import load_arena
from uavgnc.io.vehicle_yaml import VehicleFileError, dump_vehicle, list_vehicles, load_vehicle, parse_vehicle
from uavgnc.mission.flights import FlightParams, ScriptedFlight, Shape
from uavgnc.sim.vehicles import builtin_vehicle_text, vehicle_spec

INCH_M = 0.0254

# The thesis tables (Tables 2.1, 2.4, 2.5, 2.7, 2.8), typed from the thesis text:
# TOW [kg], size [mm], rotors, propeller [in], pack (cells, mAh), battery weight [kg], hover time [min].
TABLES = {
    "rog1": (3.75, (500, 500, 300), 8, 9.4, (4, 16000), 1.35, 17.0),  # 9443 props
    "rog2": (3.03, (430, 300, 200), 8, 7.0, (4, 16000), 1.35, 20.0),  # 7042 props
    "rog3": (3.16, (430, 300, 200), 8, 7.0, (4, 16000), 1.35, 20.0),
    "antx": (0.3, (200, 200, 40), 4, 3.0, (3, 950), None, 6.5),  # the table's 1.1 kg battery exceeds the TOW
    "carrier1": (2.57, (580, 580, 140), 8, 6.5, (6, 8000), 1.1, 16.0),  # 6535 props
}


def test_the_five_airframes_are_shipped():
    assert set(list_vehicles()) == set(TABLES)


@pytest.mark.parametrize("name", sorted(TABLES))
def test_each_shipped_file_loads_to_its_thesis_table(name):
    tow, size_mm, n_rotors, prop_in, (cells, mah), battery_kg, hover_min = TABLES[name]
    v = load_vehicle(name)
    assert v.name == name and v.sensor_suite == name
    assert v.takeoff_mass_kg == tow
    assert v.frame_size_m == pytest.approx(tuple(s / 1000 for s in size_mm), abs=1e-12)
    assert v.n_rotors == n_rotors
    assert v.geometry.propeller_diameter_m == pytest.approx(prop_in * INCH_M, abs=1e-3)
    assert (v.battery_cells, v.battery_capacity_ah) == (cells, pytest.approx(mah / 1000))
    if battery_kg is not None:
        assert v.battery_mass_kg == battery_kg
    else:  # ANT-X: a 3S 950 mAh LiPo weighs ~80 g, a quarter of the 0.3 kg TOW
        assert 0 < v.battery_mass_kg < 0.5 * tow
    assert v.hover_endurance_s == pytest.approx(hover_min * 60.0)
    # the stated assumptions: linear drag 0.10 s⁻¹ x TOW horizontally, 0.15 s⁻¹ x TOW vertically
    assert v.linear_drag_n_s_m == pytest.approx((0.10 * tow, 0.10 * tow, 0.15 * tow), rel=1e-12)
    # the sim's built-in table is the file, and the FCU's airframe catalogue (core.airframe) agrees with it
    assert vehicle_spec(name) == v
    assert v.geometry == airframe_geometry(name)


def test_carrier_has_the_landing_plate_of_section_5_2():
    assert load_vehicle("carrier1").top_plate_radius_m == 0.25  # r_t of §5.2
    assert all(load_vehicle(n).top_plate_radius_m == 0.0 for n in ("rog1", "rog2", "rog3", "antx"))


@pytest.mark.parametrize("name", sorted(TABLES))
def test_show_then_load_gives_the_same_vehicle(name, tmp_path):
    shipped = tmp_path / f"{name}.yaml"
    shipped.write_text(builtin_vehicle_text(name))  # what ``uavgnc vehicle show NAME > my.yaml`` writes
    assert load_vehicle(shipped) == load_vehicle(name)
    dumped = tmp_path / "dumped.yaml"
    dump_vehicle(load_vehicle(name), dumped)  # the normalised dump keeps every float exactly
    assert load_vehicle(dumped) == load_vehicle(name)


def _edited(tmp_path, old, new, name="edited.yaml"):
    text = builtin_vehicle_text("rog2")
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(("old", "new", "needle"), [
    ("time_constant_s: 0.03", "time_constant_s: -0.03", "motors.time_constant_s must be > 0, got -0.03"),
    ("mass_kg: 0.065", "mas_kg: 0.065", "motors.mas_kg is not a vehicle field"),
    ("takeoff_mass_kg: 3.03", "takeoff_mass_kg: heavy", "takeoff_mass_kg must be a finite number, got 'heavy'"),
    ("takeoff_mass_kg: 3.03\n", "", "takeoff_mass_kg is required"),
    ("- [0.125, -0.095, 0.035, 1]", "- [0.125, -0.095, 0.035, 2]", "rotors.positions[0][3] (the spin) must be"),
    ("cells: 4", "cells: 4.5", "battery.cells must be an integer >= 1, got 4.5"),
    ("sensor_suite: rog2", "sensor_suite: rog9", "sensor_suite must name a built-in vehicle"),
    ("takeoff_mass_kg: 3.03", "takeoff_mass_kg: 30.3", "takeoff_mass_kg needs"),  # 8 x 10.6 N cannot lift it
    ("friction: 0.8", "friction: 0", "gear.friction must be > 0, got 0"),
    ("size_m: [0.22, 0.14, 0.1]", "size_m: [0.22, 0.14]", "body.size_m must be a list of 3 numbers"),
])
def test_a_bad_field_is_named_with_its_file_and_value(tmp_path, old, new, needle):
    path = _edited(tmp_path, old, new)
    with pytest.raises(VehicleFileError) as info:
        load_vehicle(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and needle in message, message


def test_unreadable_file_bad_yaml_and_unknown_name(tmp_path):
    with pytest.raises(VehicleFileError, match="cannot read the vehicle file"):
        load_vehicle(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(VehicleFileError, match=r"bad\.yaml: invalid YAML"):
        load_vehicle(bad)
    with pytest.raises(VehicleFileError, match="unknown vehicle 'quadzilla'; built-in vehicles: rog1"):
        load_vehicle("quadzilla")
    with pytest.raises(VehicleFileError, match=r"<mine>: .*must be a mapping"):
        parse_vehicle(["rog2"], "<mine>")


def test_a_heavier_user_vehicle_hovers_with_its_own_mass(tmp_path):
    # GIVEN a copy of ROG-2 renamed and 0.6 kg heavier (e.g. a payload in the body box)
    path = _edited(tmp_path, "name: rog2", "name: my_rog2", "my.yaml")
    path.write_text(path.read_text().replace("takeoff_mass_kg: 3.03", "takeoff_mass_kg: 3.63"))
    v = load_vehicle(path)
    assert v.name == "my_rog2" and v.sensor_suite == "rog2" and v.body_mass_kg == pytest.approx(2.99)
    # WHEN it takes off and hovers for a few simulated seconds
    loop = ClosedLoop(load_arena("ldc"), v, ScriptedFlight(Shape.HOVER, FlightParams(altitude_m=1.0)),
                      LoopParams(duration_s=6.0))
    result = loop.run()
    # THEN the simulated body weighs the file's TOW, the rotors carry it, and it holds 1 m
    assert loop.sim.mass_kg == pytest.approx(3.63, rel=1e-9)
    assert not result.crashed and result.manoeuvre_start_s is not None
    assert float(np.sum(loop.sim.rotor_thrusts_n())) == pytest.approx(3.63 * GRAVITY_M_S2, rel=0.03)
    a = result.trace.arrays()
    late = a["t_s"] > result.manoeuvre_start_s + 1.0
    assert np.max(np.abs(a["position"][late] - a["reference"][late])) < 0.05
    assert a["position"][-1][2] - a["position"][0][2] == pytest.approx(1.0, abs=0.1)  # climbed to ~1 m


def test_a_renamed_vehicle_carries_the_sensors_and_cameras_of_its_suite(tmp_path):
    # GIVEN a copy of ANT-X under another name (its file says sensor_suite: antx)
    v = load_vehicle(_edited_antx(tmp_path))
    # WHEN the loop simulates its sensors (no rendering: cameras=False)
    loop = ClosedLoop(load_arena("ldc"), v, ScriptedFlight(Shape.HOVER), LoopParams(duration_s=0.1),
                      sensing=SensingParams(cameras=False))
    # THEN it has ANT-X's suite (Pixhawk Mini IMU, baro, mag; no VO) and ANT-X's downward camera in MuJoCo
    assert loop.sensors is not None and set(loop.sensors.suite.rates_hz) == {"imu", "baro", "mag"}
    assert mujoco.mj_name2id(loop.sim.model, mujoco.mjtObj.mjOBJ_CAMERA, "uav:down") >= 0


def _edited_antx(tmp_path):
    path = tmp_path / "tiny.yaml"
    path.write_text(builtin_vehicle_text("antx").replace("name: antx", "name: tiny", 1))
    return path
