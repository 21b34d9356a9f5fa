"""Battery model: hover endurance of the thesis tables, P ∝ T^{3/2}, sag I·R₀, RC recovery, coulomb counting."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from uavgnc.core.airframe import GRAVITY_M_S2
from uavgnc.sim.battery import LIPO_OCV_V, Battery, BatteryParams, battery_params_for
from uavgnc.sim.vehicles import vehicle_names, vehicle_spec

SOC_GRID = np.linspace(0.0, 1.0, len(LIPO_OCV_V))


def _hover_thrusts(name):
    v = vehicle_spec(name)
    return v, [v.takeoff_mass_kg * GRAVITY_M_S2 / v.n_rotors] * v.n_rotors


def _ode_time_to_empty(p: BatteryParams, power_w: float) -> float:
    """Independent solution of the stated equations (solve_ivp, events): V = n(OCV − v1' − R0 I), P = V I,
    dSoC/dt = −I/3600Q, dv1/dt = (R1 I − v1)/τ1, empty at SoC = empty_soc or V = n·cut-off."""
    n = p.n_cells
    r0, r1 = n * p.r0_cell_ohm, n * p.r1_cell_ohm

    def current(y):
        e = n * np.interp(y[0], SOC_GRID, p.ocv_v) - y[1]
        return (e - math.sqrt(e * e - 4 * r0 * power_w)) / (2 * r0), e  # smaller root of R0 I² − E I + P = 0

    def rhs(_t, y):
        i, _ = current(y)
        return [-i / (3600 * p.capacity_ah), (r1 * i - y[1]) / p.tau1_s]

    def soc_event(_t, y):
        return y[0] - p.empty_soc

    def volt_event(_t, y):
        i, e = current(y)
        return e - r0 * i - n * p.cutoff_v_cell

    soc_event.terminal = volt_event.terminal = True
    sol = solve_ivp(rhs, (0, 1e5), [1.0, 0.0], events=(soc_event, volt_event), rtol=1e-8, atol=1e-10)
    return min(float(t[0]) for t in sol.t_events if len(t))


@pytest.mark.parametrize("name", vehicle_names())
def test_hover_at_takeoff_mass_lasts_the_tables_hover_time(name):
    # GIVEN the vehicle's pack, full, WHEN every rotor holds m g / n until the pack is empty
    v, thrusts = _hover_thrusts(name)
    b = Battery.for_vehicle(v)
    dt, t = 0.02, 0.0
    while not b.empty and t < 2 * v.hover_endurance_s:
        b.update(dt, thrusts)
        t += dt
    # THEN it lasted the table's hover time (ROG-2: 20 min, Table 2.4) within 1 %
    assert b.empty
    assert t == pytest.approx(v.hover_endurance_s, rel=0.01)
    # and the stated ODE, solved independently at the same power, agrees
    power = b.k_w_per_n15 * v.n_rotors * thrusts[0] ** 1.5
    assert power == pytest.approx(b.hover_power_w, rel=1e-12)
    assert _ode_time_to_empty(b.params, power) == pytest.approx(v.hover_endurance_s, rel=0.01)
    # the energy delivered is the usable energy; the summary says so
    assert b.summary().energy_used_fraction == pytest.approx(1.0, abs=0.01)


def test_rog2_is_20_minutes_on_a_4s_16ah_pack():
    assert vehicle_spec("rog2").hover_endurance_s == 20 * 60.0
    # the packs of Tables 2.4, 2.7, 2.8 (4S 16 000 mAh, 3S 950 mAh, 6S 8000 mAh), now in the vehicle files
    for name, pack in (("rog2", (4, 16.0)), ("antx", (3, 0.95)), ("carrier1", (6, 8.0))):
        assert (vehicle_spec(name).battery_cells, vehicle_spec(name).battery_capacity_ah) == pack
    p = battery_params_for("rog2")
    assert p.n_cells == 4 and p.capacity_ah == 16.0
    assert p.r0_cell_ohm == pytest.approx(0.025 / 16.0)
    with pytest.raises(KeyError, match="rog2"):
        battery_params_for("nope")


def test_lossless_pack_hover_power_is_the_open_circuit_energy_over_the_hover_time():
    # GIVEN no resistance and no cut-off: the hover power is ∫OCV dQ / T (trapezoid of the chart: exact)
    p = BatteryParams(n_cells=4, capacity_ah=16.0, r0_cell_ohm=0.0, r1_cell_ohm=0.0, cutoff_v_cell=0.0)
    b = Battery(p, n_rotors=8, hover_thrust_per_rotor_n=3.7, hover_endurance_s=1200.0)
    ocv = np.array(LIPO_OCV_V)
    area = 0.05 * (ocv.sum() - 0.5 * (ocv[0] + ocv[-1]))  # ∫₀¹ OCV(s) ds [V]
    assert b.hover_power_w == pytest.approx(3600 * 16.0 * 4 * area / 1200.0, rel=1e-9)
    assert b.k_w_per_n15 == pytest.approx(b.hover_power_w / (8 * 3.7**1.5), rel=1e-12)


def test_doubling_thrust_multiplies_power_by_2_to_the_1_5():
    b = Battery.for_vehicle(vehicle_spec("rog2"))
    t = np.array([1.0, 2.0, 3.0, 4.0, 3.5, 2.5, 1.5, 0.5])
    assert b.motor_power_w(2 * t) == pytest.approx(2**1.5 * b.motor_power_w(t), rel=1e-12)
    assert b.motor_power_w([0.0] * 8) == 0.0
    assert b.motor_power_w([-1.0, 4.0]) == b.motor_power_w([0.0, 4.0])  # no negative thrust power


def test_sag_at_a_load_step_is_i_r0_and_the_rc_pair_recovers_with_tau1():
    # GIVEN a rested full 4S pack with R0 = 2 mΩ, R1 = 1 mΩ per cell, τ1 = 20 s
    p = BatteryParams(n_cells=4, capacity_ah=16.0, r0_cell_ohm=0.002, r1_cell_ohm=0.001, tau1_s=20.0)
    b = Battery(p, n_rotors=8, hover_thrust_per_rotor_n=3.7, hover_endurance_s=1200.0)
    assert b.voltage_v == pytest.approx(4 * 4.20)
    # WHEN a 700 W load is switched on (one 1 µs step: no time for the RC pair)
    b.step_power(1e-6, 700.0)
    # THEN I solves 0.008 I² − 16.8 I + 700 = 0 and the sag is I·R0 (pack: 4 × 2 mΩ)
    i = (16.8 - math.sqrt(16.8**2 - 4 * 0.008 * 700.0)) / (2 * 0.008)
    assert b.current_a == pytest.approx(i, rel=1e-9)
    assert 16.8 - b.voltage_v == pytest.approx(i * 0.008, rel=1e-4)
    assert b.voltage_v * b.current_a == pytest.approx(700.0, rel=1e-6)
    # WHEN the load runs 200 s (10 τ1) the RC pair adds I·R1 of sag; on removal the voltage jumps by I·R0,
    for _ in range(2000):
        b.step_power(0.1, 700.0)
    i_end, v_loaded = b.current_a, b.voltage_v
    ocv = 4 * float(np.interp(b.soc, SOC_GRID, LIPO_OCV_V))
    assert ocv - v_loaded == pytest.approx(i_end * (0.008 + 0.004), rel=2e-3)
    b.step_power(1e-6, 0.0)
    assert b.voltage_v - v_loaded == pytest.approx(i_end * 0.008, rel=1e-3)
    # then the remaining I·R1 decays as exp(−t/τ1)
    for _ in range(200):
        b.step_power(0.1, 0.0)
    assert ocv - b.voltage_v == pytest.approx(i_end * 0.004 * math.exp(-1.0), rel=5e-3)


def test_coulomb_counting_one_c_on_a_flat_cell_empties_in_one_hour():
    # GIVEN a lossless 4S 16 Ah pack whose cells sit at 4.0 V whatever the charge
    p = BatteryParams(n_cells=4, capacity_ah=16.0, r0_cell_ohm=0.0, r1_cell_ohm=0.0, ocv_v=(4.0, 4.0),
                      cutoff_v_cell=3.0)
    b = Battery(p, n_rotors=4, hover_thrust_per_rotor_n=5.0, hover_endurance_s=3600.0)
    # THEN the hover power is 16 V × 16 A (1 C for one hour) and 1800 s of it leave half the charge
    assert b.hover_power_w == pytest.approx(256.0, rel=1e-9)
    for _ in range(1800):
        b.update(1.0, [5.0] * 4)
    assert b.current_a == pytest.approx(16.0)
    assert b.percentage == pytest.approx(0.5, abs=1e-9)
    s = b.state(1_800_000_000)
    assert s.charge_ah == pytest.approx(8.0) and s.capacity_ah == 16.0 and s.voltage_v == pytest.approx(16.0)
    assert s.power_w == pytest.approx(256.0) and s.n_cells == 4 and not s.empty
    assert b.summary().charge_used_ah == pytest.approx(8.0) and b.summary().energy_delivered_wh == pytest.approx(128)


def test_cutoff_voltage_empties_the_pack_under_load_and_latches():
    # GIVEN a pack at 10 % charge WHEN it must deliver more power than its cut-off allows
    p = battery_params_for("antx", initial_soc=0.10)
    b = Battery(p, n_rotors=4, hover_thrust_per_rotor_n=0.3 * GRAVITY_M_S2 / 4, hover_endurance_s=390.0)
    b.step_power(0.004, 4 * b.hover_power_w)
    # THEN the pack is empty (cut-off, not charge) and delivers nothing afterwards, even once it has rested
    assert b.empty and b.empty_at_s is not None and b.percentage > 0.09
    b.step_power(0.004, b.hover_power_w)
    assert b.current_a == 0.0 and b.power_w == 0.0
    for _ in range(100):
        b.step_power(1.0, 0.0)
    assert b.empty and b.state(0).empty
    assert b.voltage_v > 3 * p.cutoff_v_cell  # the resting voltage recovered


def test_starting_at_empty_charge_is_empty_and_bad_parameters_name_the_field():
    p = battery_params_for("rog2", initial_soc=0.0)
    assert Battery.for_vehicle(vehicle_spec("rog2"), p).empty
    with pytest.raises(ValueError, match="initial_soc"):
        BatteryParams(initial_soc=1.5)
    with pytest.raises(ValueError, match="n_cells"):
        BatteryParams(n_cells=0)
    with pytest.raises(ValueError, match="ocv_v"):
        BatteryParams(ocv_v=(4.2, 3.0))
    with pytest.raises(ValueError, match="avionics"):
        Battery(BatteryParams(aux_power_w=1e4), n_rotors=8, hover_thrust_per_rotor_n=3.7, hover_endurance_s=1200.0)
