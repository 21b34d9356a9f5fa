"""Battery in the closed loop: the commander's low-battery land failsafe (GIVEN/WHEN/THEN), BatteryState on
the bus and in the MCAP log, failsafe landing from a nearly empty pack, motors cut when the pack is empty."""

import math

import numpy as np
import pytest

from uavgnc.core.messages import BatteryState, CommandKind, FlightMode, Odometry, TrajectorySetpoint, VehicleCommand
from uavgnc.core.rotations import euler_to_quat
from uavgnc.fcu.commander import Commander, CommanderParams
from uavgnc.fcu.flight_controller import FlightControllerParams
from uavgnc.harness.loop import ClosedLoop, LoopParams, Topics
from uavgnc.io.arena_yaml import load_arena
from uavgnc.io.mcap_log import McapLogger, read_mcap
from uavgnc.mission.flights import FlightParams, ScriptedFlight, Shape
from uavgnc.sim.battery import battery_params_for
from uavgnc.sim.engine import SimEngine, SimParams
from uavgnc.sim.vehicles import vehicle_spec

S = 1_000_000


def odom(pos=(0.0, 0.0, 0.0), yaw=0.0):
    return Odometry(0, pos, euler_to_quat(0.0, 0.0, yaw), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def battery(t_us, percentage, empty=False):
    return BatteryState(t_us, 14.8, 40.0, 16.0 * percentage, 16.0, percentage, n_cells=4, empty=empty)


def in_offboard(params=None):
    """A commander flying offboard at (2, 1, 1.5) m, yaw 0.3 rad."""
    c = Commander(params)
    c.handle_command(VehicleCommand(0, CommandKind.ARM), odom(), True)
    c.handle_command(VehicleCommand(0, CommandKind.TAKEOFF, 1.5), odom(), True)
    c.update(4 * S, odom((0.0, 0.0, 1.5)), landed=False)
    c.handle_setpoint(TrajectorySetpoint(4 * S, position=(2.0, 1.0, 1.5)))
    assert c.handle_command(VehicleCommand(4 * S, CommandKind.OFFBOARD), odom((0.0, 0.0, 1.5)), False)
    c.handle_setpoint(TrajectorySetpoint(5 * S, position=(2.0, 1.0, 1.5)))
    c.update(5 * S, odom((2.0, 1.0, 1.5), 0.3), landed=False)
    assert c.mode is FlightMode.OFFBOARD
    return c


# --- commander ----------------------------------------------------------------------------------------


def test_commander_lands_with_a_failsafe_when_the_battery_goes_low():
    # GIVEN an offboard flight with set-points streaming
    c = in_offboard()
    # WHEN 16 % remain THEN nothing changes (threshold 15 %, PX4 BAT_LOW_THR)
    c.handle_battery(battery(5 * S, 0.16))
    c.handle_setpoint(TrajectorySetpoint(5 * S + 20_000, position=(2.0, 1.0, 1.5)))
    c.update(5 * S + 20_000, odom((2.0, 1.0, 1.5), 0.3), landed=False)
    assert c.mode is FlightMode.OFFBOARD and not c.failsafe
    # WHEN 14.9 % remain THEN at the next step: LAND here with a failsafe, whatever the companion streams
    c.handle_battery(battery(5 * S + 100_000, 0.149))
    c.handle_setpoint(TrajectorySetpoint(5 * S + 104_000, position=(3.0, 1.0, 1.5)))
    sp = c.update(5 * S + 104_000, odom((2.1, 1.05, 1.5), 0.3), landed=False)
    assert c.mode is FlightMode.LAND and c.failsafe and c.status.failsafe
    assert "low battery" in c.status.reason and "14.9%" in c.status.reason
    np.testing.assert_allclose(sp.position[:2], [2.1, 1.05])
    assert math.isnan(sp.position[2]) and sp.velocity[2] == pytest.approx(-0.5) and sp.yaw == pytest.approx(0.3)
    # AND offboard, hold and take-off are refused while low; landing is not
    for kind in (CommandKind.OFFBOARD, CommandKind.HOLD):
        assert not c.handle_command(VehicleCommand(6 * S, kind), odom((2.1, 1.05, 1.0)), False)
        assert "low battery" in c.status.reason
    assert c.handle_command(VehicleCommand(6 * S, CommandKind.LAND), odom((2.1, 1.05, 1.0)), False)
    assert c.mode is FlightMode.LAND
    # AND on touch-down it disarms as every landing does
    c.update(9 * S, odom((2.1, 1.05, 0.0)), landed=True)
    assert c.mode is FlightMode.DISARMED


def test_low_battery_on_the_ground_refuses_arming_and_aborts_a_take_off_not_yet_lifted():
    # GIVEN a commander on the ground WHEN the battery is low THEN ARM is refused
    c = Commander()
    c.handle_battery(battery(0, 0.10))
    assert not c.handle_command(VehicleCommand(0, CommandKind.ARM), odom(), True)
    assert "arm rejected: low battery" in c.status.reason and c.mode is FlightMode.DISARMED
    # GIVEN a take-off accepted but not lifted WHEN the battery goes low THEN the take-off is aborted
    c = Commander()
    c.handle_command(VehicleCommand(0, CommandKind.ARM), odom(), True)
    assert c.handle_command(VehicleCommand(0, CommandKind.TAKEOFF, 1.0), odom(), True)
    c.handle_battery(battery(10_000, 0.14))
    assert c.update(20_000, odom(), landed=True) is None
    assert c.mode is FlightMode.DISARMED and "take-off aborted" in c.status.reason


def test_an_empty_pack_lands_even_with_the_low_threshold_off_and_no_battery_changes_nothing():
    c = in_offboard(CommanderParams(low_battery_fraction=0.0))
    c.handle_battery(battery(5 * S + 10_000, 0.02))
    c.update(5 * S + 20_000, odom((2.0, 1.0, 1.5)), landed=False)
    assert c.mode is FlightMode.OFFBOARD  # 2 % is not below 0 %
    c.handle_battery(battery(5 * S + 30_000, 0.02, empty=True))
    c.update(5 * S + 40_000, odom((2.0, 1.0, 1.5)), landed=False)
    assert c.mode is FlightMode.LAND and "battery empty" in c.status.reason
    with pytest.raises(ValueError, match="low_battery_fraction"):
        CommanderParams(low_battery_fraction=1.0)


# --- closed loop --------------------------------------------------------------------------------------


def _loop(duration_s, pack=None, fcu_params=None, recorders=()):
    flight = ScriptedFlight(Shape.HOVER, FlightParams(), math.inf)
    return ClosedLoop(load_arena("ldc"), vehicle_spec("rog2"), flight, LoopParams(duration_s=duration_s),
                      battery=pack, fcu_params=fcu_params, recorders=recorders)


def test_hover_publishes_a_draining_battery_state_and_logs_it_as_sensor_msgs(tmp_path):
    # GIVEN ROG-2 on a full 4S 16 Ah pack hovering 8 s, the bus logged to MCAP
    path = tmp_path / "log.mcap"
    with McapLogger(path) as logger:
        loop = _loop(8.0, recorders=(logger.record,))
        seen: list[BatteryState] = []
        loop.bus.subscribe(Topics.BATTERY, seen.append)
        result = loop.run()
    # THEN BatteryState arrives at 10 Hz, its charge falls step after step once the rotors spin
    assert len(seen) == 81 and result.topic_counts[Topics.BATTERY] == 81
    pct = np.array([b.percentage for b in seen])
    assert pct[0] == 1.0 and np.all(np.diff(pct) <= 0.0) and np.all(np.diff(pct[5:]) < 0.0)
    # the loaded voltage is below the full-pack 16.8 V (sag) and above the 13.2 V cut-off
    volts = np.array([b.voltage_v for b in seen[5:]])
    assert np.all(volts < 16.8) and np.all(volts > 13.2)
    # in hover the pack delivers the hover power (P = 706 W for 20 min of 4S 16 Ah; the 8 s draw ≈ 43 A)
    hover = [b for b in seen if b.t_us > 5 * S]
    assert all(b.power_w == pytest.approx(loop.battery.hover_power_w, rel=0.05) for b in hover)
    assert all(30.0 < b.current_a < 60.0 for b in hover)
    # the summary: ~8 s of a 1200 s hover used; nothing empty
    s = result.battery
    assert s is not None and s.empty_time_s is None and s.initial_percentage == 1.0
    assert 6.0 / 1200.0 < s.energy_used_fraction < 8.5 / 1200.0
    assert s.final_percentage == pytest.approx(seen[-1].percentage, abs=1e-4)
    # the trace has percentage and voltage at the truth rate
    a = result.trace.arrays()
    assert a["battery_percentage"].shape == a["t_s"].shape == a["battery_voltage_v"].shape
    assert a["battery_percentage"][-1] < a["battery_percentage"][0] == 1.0
    # the MCAP log decodes as sensor_msgs/BatteryState with ROS conventions (current < 0 when discharging)
    rows = [(d, m) for topic, d, _, m in read_mcap(path) if topic == Topics.BATTERY]
    assert len(rows) == 81 and rows[-1][0] == "sensor_msgs/msg/BatteryState"
    last = rows[-1][1]
    assert last.percentage == pytest.approx(seen[-1].percentage, rel=1e-6)
    assert last.current == pytest.approx(-seen[-1].current_a, rel=1e-6)
    assert len(last.cell_voltage) == 4 and sum(last.cell_voltage) == pytest.approx(seen[-1].voltage_v, rel=1e-6)
    assert last.power_supply_technology == 3 and last.power_supply_health == 1  # LIPO, GOOD


def test_a_nearly_empty_pack_lands_by_the_low_battery_failsafe():
    # GIVEN a pack at 15.5 % (0.5 % above the threshold: ≈ 6 s of hover)
    loop = _loop(14.0, battery_params_for("rog2", initial_soc=0.155))
    statuses = []
    loop.bus.subscribe(Topics.STATUS, statuses.append)
    result = loop.run()
    # THEN the commander switched to LAND by the failsafe, after take-off, when the charge crossed 15 %
    failsafe = [s for s in statuses if s.mode is FlightMode.LAND and s.failsafe]
    assert failsafe and "low battery" in failsafe[0].reason
    t_land = failsafe[0].t_us * 1e-6
    a = result.trace.arrays()
    t_cross = a["t_s"][np.argmax(a["battery_percentage"] < 0.15)]
    assert abs(t_land - t_cross) < 0.15  # battery published at 10 Hz, status at 50 Hz
    assert 3.0 < t_land < 12.0
    # AND it ended disarmed on its gear, not crashed, the pack not empty
    assert result.final_status.mode is FlightMode.DISARMED and result.resting_on_gear and not result.crashed
    assert result.battery.empty_time_s is None and 0.14 < result.battery.final_percentage < 0.15


def test_an_empty_pack_cuts_the_motors_and_the_vehicle_drops():
    # GIVEN the low-battery failsafe off and a pack at 2.8 % (empty at the 13.2 V cut-off after ≈ 10 s)
    v = vehicle_spec("rog2")
    sim = SimEngine(load_arena("ldc"), v, SimParams())
    fcu = FlightControllerParams(mass_kg=sim.mass_kg, inertia_diag_kg_m2=tuple(sim.inertia_diag_kg_m2),
                                 geometry=v.geometry, commander=CommanderParams(low_battery_fraction=0.0))
    loop = _loop(12.0, battery_params_for("rog2", initial_soc=0.028), fcu_params=fcu)
    result = loop.run()
    # THEN the pack went empty in flight, the motors stopped and the drone fell to the floor
    t_empty = result.battery.empty_time_s
    assert t_empty is not None and 4.0 < t_empty < 11.5
    assert loop.battery.empty and np.all(loop.sim.commanded_thrusts_n() == 0.0)
    a = result.trace.arrays()
    before = a["position"][a["t_s"] < t_empty][-1, 2]
    assert before > 0.8  # it was hovering at 1 m above the take-off height
    assert a["position"][-1, 2] == pytest.approx(sim.rest_height_m, abs=0.02)
    assert result.battery.min_voltage_v == pytest.approx(4 * 3.3, abs=0.05)
