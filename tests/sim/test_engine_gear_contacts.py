"""``SimEngine.gear_contacts`` / ``foot_points_m``: where the landing gear touches, against the vehicle's numbers.

ROG-2's gear (sim/vehicles.py): foot centres at (±0.10, ±0.12) m from the CoM in xy, legs FR, FL, RL, RR, so a
level vehicle at (x, y) with yaw ψ has its feet at (x, y) + R_z(ψ)(±0.10, ±0.12), on the surface below.
"""

import math

import numpy as np
import pytest

from uavgnc.io.arena_yaml import load_arena
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.vehicles import vehicle_spec

FOOT_XY = np.array([[0.10, -0.12], [0.10, 0.12], [-0.10, 0.12], [-0.10, -0.12]])  # FR, FL, RL, RR


@pytest.fixture(scope="module")
def engine():
    return SimEngine(load_arena("ldc2021"), vehicle_spec("rog2"))


def expected_feet(xy, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.asarray(xy) + FOOT_XY @ np.array([[c, s], [-s, c]])


def settle(e, seconds=0.4):
    while e.time_us < seconds * 1e6:
        e.advance(e.time_us, e.time_us + 4_000)


def test_resting_on_the_floor_the_four_feet_touch_it_at_the_footprint(engine):
    xy, yaw = (-8.8, -0.8), 0.3  # pad 1
    engine.reset(xy, yaw)
    settle(engine)
    g = engine.gear_contacts()
    assert g.legs == (0, 1, 2, 3) and g.touching == ("floor",) * 4 and g.other_parts == ()
    np.testing.assert_allclose(g.points_m[:, :2], expected_feet(xy, yaw), atol=1e-4)
    np.testing.assert_allclose(g.points_m[:, 2], 0.0, atol=1e-3)
    np.testing.assert_allclose(g.feet_m, g.points_m, atol=1e-3)
    # the footprint: 0.20 m along body x, 0.24 m along body y, centred on the vehicle
    assert np.linalg.norm(g.points_m[0] - g.points_m[3]) == pytest.approx(0.20, abs=1e-4)  # FR-RR
    assert np.linalg.norm(g.points_m[0] - g.points_m[1]) == pytest.approx(0.24, abs=1e-4)  # FR-FL
    assert np.linalg.norm(g.points_m[1] - g.points_m[2]) == pytest.approx(0.20, abs=1e-4)  # FL-RL
    np.testing.assert_allclose(g.points_m[:, :2].mean(axis=0), xy, atol=1e-4)


@pytest.mark.parametrize(("xy", "box", "top"), [((1.0, -1.0), "obstacle:b5", 2.0), ((0.6, 3.1), "obstacle:b4", 0.7)])
def test_on_a_box_pad_the_feet_touch_the_box_top(engine, xy, box, top):
    engine.reset(xy, 0.0)
    settle(engine)
    g = engine.gear_contacts()
    assert g.legs == (0, 1, 2, 3) and g.touching == (box,) * 4 and g.other_parts == ()
    np.testing.assert_allclose(g.points_m[:, :2], expected_feet(xy, 0.0), atol=1e-4)
    np.testing.assert_allclose(g.points_m[:, 2], top, atol=1e-3)
    assert engine.resting_on_gear() and not engine.crashed


def test_in_the_air_nothing_touches_and_the_feet_move_with_the_body(engine):
    engine.reset((0.0, 0.0), 0.0)
    rest_height = engine.ground_truth().position[2]  # CoM height with the feet on the floor
    engine.reset((0.0, 0.0), 0.0, z_m=1.5)
    g = engine.gear_contacts()
    assert g.points_m.shape == (0, 3) and g.legs == () and g.legs_in_contact == frozenset()
    np.testing.assert_allclose(engine.foot_points_m()[:, 2], 1.5 - rest_height, atol=1e-3)
    np.testing.assert_allclose(engine.foot_points_m()[:, :2], FOOT_XY, atol=1e-9)


def test_upside_down_the_body_touches_and_no_foot_does(engine):
    engine.reset((0.0, 0.0), z_m=0.05, orientation=(0.0, 1.0, 0.0, 0.0))  # rolled by π
    g = engine.gear_contacts()
    assert g.legs == () and {part for part, _ in g.other_parts} == {"uav:body"}
    assert all(other == "floor" for _, other in g.other_parts)
    assert np.all(g.feet_m[:, 2] > 0.1)  # the feet point up
