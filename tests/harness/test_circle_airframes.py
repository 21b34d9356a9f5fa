"""Why ``uavgnc sim circle`` flies every airframe, 0.3 kg to 3.75 kg, with the same error and tilt.

The circle (Table 3.1: r = 1 m, ω = 0.6 rad/s) is a problem of the position loop's kinematics, and nothing in
that loop depends on the airframe:

* the position/velocity gains are in acceleration units (``fcu.control.position``); the mass only turns the
  specific thrust t into newtons, with the simulated vehicle's own mass as the nominal one;
* the drag is assumed proportional to the take-off mass (every vehicle file: 0.10 s⁻¹ × TOW horizontally), so
  the drag per unit mass c' = 0.1 s⁻¹ is the same on every airframe;
* the rate loop multiplies its angular-acceleration demand by the vehicle's inertia, so the attitude closed
  loop does not depend on it either; the motors' τ (20–35 ms) are far faster than that loop, and at 0.36 m/s²
  no limit is reached (hover at 26–46 % of the thrust; tilt 2.2° of the 35° limit).

Per horizontal axis, with v_0 = K_r (r − x) + ṙ, a = (K_v + K_i/s)(v_0 − ẋ) − K_d N s/(s + N) ẋ + r̈ and
ẍ = a − c' ẋ (ideal attitude):

    E/R = (D(s) s² + c' s) / ((1 + D(s)) s² + c' s + C(s)),   C = (K_v + K_i/s)(K_r + s),  D = K_d N/(s + N)

so the circle's radial error is r |E/R(jω)| = 2.157 cm, the same for every mass; the flown circle has the
radius r |X/R(jω)| = 1.0114 m and the tilt is tan θ = ω r_flown √(ω² + c'²) / g (centripetal acceleration
plus the drag to overcome): 2.155°, against tan θ = ω² r / g = 2.10° without the drag. The simulation flies
2.08 cm over 8–13 s and 2.00 cm over 25–30 s, once the slow pole of K_i = 0.4 s⁻² has settled (the attitude
loop's lag, ~15 rad/s, takes the last 0.15 cm off), on ANT-X and ROG-1 alike to 0.01 %, at 2.162°. The
3.13° the CLI reports as ``max_tilt_deg`` is the peak during the 2-s ramp of the angular speed (r θ̈ up to
0.45 m/s²), and its RMSE of 2.02 cm (30 s) includes the integrator's transient; both are kinematics too.

What does differ between airframes is whatever is not per unit mass: a gust (a force in newtons) moves ANT-X
12.5 times (the mass ratio) further than ROG-1.
"""

import math

import numpy as np
import pytest

from uavgnc.core.airframe import GRAVITY_M_S2
from uavgnc.fcu.control.position import PositionControlParams
from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.harness.metrics import tilt_deg
from uavgnc.io.arena_yaml import load_arena
from uavgnc.io.vehicle_yaml import list_vehicles, load_vehicle
from uavgnc.mission.flights import FlightParams, ScriptedFlight, Shape

RADIUS_M, OMEGA = 1.0, 0.6  # Table 3.1


def _loop_response(omega: float, drag_per_mass: float) -> tuple[complex, complex]:
    """(E/R, X/R) at s = jω of one horizontal axis of the position loop with an ideal attitude (see above)."""
    p = PositionControlParams()
    s = 1j * omega
    C = (p.vel_p_xy + p.vel_i_xy / s) * (p.pos_p_xy + s)
    D = p.vel_d_xy * p.vel_d_cutoff_rad_s / (s + p.vel_d_cutoff_rad_s)
    den = (1 + D) * s**2 + drag_per_mass * s + C
    E = (D * s**2 + drag_per_mass * s) / den
    return E, 1 - E


def test_the_drag_per_unit_mass_is_the_same_on_every_airframe():
    ratios = {n: np.array(load_vehicle(n).linear_drag_n_s_m) / load_vehicle(n).takeoff_mass_kg for n in list_vehicles()}
    for r in ratios.values():
        assert r == pytest.approx([0.10, 0.10, 0.15], rel=1e-12)


def test_the_circle_error_and_tilt_from_the_gains():
    E, X = _loop_response(OMEGA, 0.10)
    assert abs(E) * RADIUS_M == pytest.approx(0.02157, abs=1e-5)
    flown_r = abs(X) * RADIUS_M
    tilt = math.degrees(math.atan(OMEGA * flown_r * math.hypot(OMEGA, 0.10) / GRAVITY_M_S2))
    assert tilt == pytest.approx(2.155, abs=1e-3)
    # without drag and with a perfect loop: the pure a = ω² r geometry
    assert math.degrees(math.atan(OMEGA**2 * RADIUS_M / GRAVITY_M_S2)) == pytest.approx(2.1017, abs=1e-4)


def _circle(name: str) -> tuple[float, float]:
    """Steady radial error [m] and tilt [deg] of the Table 3.1 circle, over 8–13 s (after the 2-s ramp)."""
    flight = ScriptedFlight(Shape.CIRCLE, FlightParams(radius_m=RADIUS_M, angular_rate_rad_s=OMEGA))
    result = ClosedLoop(load_arena("ldc"), load_vehicle(name), flight, LoopParams(duration_s=13.0)).run()
    a = result.trace.arrays()
    steady = a["t_s"] >= 8.0
    err = np.linalg.norm((a["position"] - a["reference"])[steady, :2], axis=1)
    return float(err.mean()), float(tilt_deg(a["orientation"][steady]).mean())


def test_the_lightest_and_heaviest_airframes_fly_the_derived_circle():
    E, X = _loop_response(OMEGA, 0.10)
    tilt = math.degrees(math.atan(OMEGA * abs(X) * RADIUS_M * math.hypot(OMEGA, 0.10) / GRAVITY_M_S2))
    (e_light, t_light), (e_heavy, t_heavy) = _circle("antx"), _circle("rog1")  # 0.3 kg and 3.75 kg
    for e, t in ((e_light, t_light), (e_heavy, t_heavy)):
        # the ideal-attitude loop is the upper bound; the attitude lag takes off < 10 %
        assert 0.90 * abs(E) * RADIUS_M < e < abs(E) * RADIUS_M
        assert t == pytest.approx(tilt, rel=0.01)
    assert e_light == pytest.approx(e_heavy, rel=0.005) and t_light == pytest.approx(t_heavy, rel=0.002)


class _Gust:
    """A companion wrapper that pushes the vehicle with a world-frame force [N] over [t0, t1) (a gust: the sim
    has no wind model; the force goes on the free joint's ``qfrc_applied``, which the engine leaves alone)."""

    def __init__(self, inner, loop: ClosedLoop, force_n, t0_s: float, t1_s: float) -> None:
        self.inner, self.force, self.t0_s, self.t1_s = inner, np.asarray(force_n, dtype=float), t0_s, t1_s
        self.data = loop.sim.data
        self.dof = int(loop.sim.model.body_dofadr[loop.sim.model.body("uav").id])

    @property
    def finished(self) -> bool:
        return self.inner.finished

    def step(self, inputs):
        on = self.t0_s <= inputs.t_us / 1e6 < self.t1_s
        self.data.qfrc_applied[self.dof:self.dof + 3] = self.force if on else 0.0
        return self.inner.step(inputs)


def _gust_deviation(name: str) -> float:
    """Peak horizontal deviation [m] of a hover pushed by 0.5 N sideways for 1 s."""
    loop = ClosedLoop(load_arena("ldc"), load_vehicle(name), ScriptedFlight(Shape.HOVER), LoopParams(duration_s=8.0))
    loop.companion = _Gust(loop.companion, loop, (0.0, 0.5, 0.0), 5.0, 6.0)
    a = loop.run().trace.arrays()
    quiet, pushed = (a["t_s"] > 4.5) & (a["t_s"] < 5.0), a["t_s"] >= 5.0
    assert np.max(np.linalg.norm((a["position"] - a["reference"])[quiet, :2], axis=1)) < 1e-3
    return float(np.max(np.linalg.norm((a["position"] - a["reference"])[pushed, :2], axis=1)))


def test_a_gust_moves_the_light_airframe_by_the_mass_ratio_more():
    light, heavy = _gust_deviation("antx"), _gust_deviation("rog1")
    # a force is not per unit mass: the same loop sees 0.5/0.3 = 1.67 m/s² on ANT-X, 0.5/3.75 = 0.13 on ROG-1
    assert light > 0.2 and heavy < 0.03
    assert light / heavy == pytest.approx(3.75 / 0.3, rel=0.03)
