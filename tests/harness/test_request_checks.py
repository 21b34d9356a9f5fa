"""Requests the arena or the vehicle cannot hold are found before a flight (issue 14): expected reasons and
limits derived by hand from the arena's numbers and the circle's kinematics (v = ω r, a = ω² r)."""

import math

import numpy as np
import pytest

from uavgnc.fcu.control.position import PositionControlParams
from uavgnc.harness.request_checks import path_problem, point_problem, shape_problem
from uavgnc.mission.flights import FlightParams, Shape
from uavgnc.sim.arena import ArenaSpec, BoxObstacle

# 10 x 6 x 3 m, one 1 x 1 x 2 m box centred at (2, 0), take-off at the centre of the floor
ARENA = ArenaSpec(name="test", size_m=(10.0, 6.0, 3.0),
                  boxes=(BoxObstacle(name="b", center_xy=(2.0, 0.0), footprint=(1.0, 1.0), height=2.0),),
                  start_position=(-2.0, 0.0, 0.0))


@pytest.mark.parametrize(("point", "fragment"), [
    ((0.0, 0.0, 1.0), None),
    ((4.69, 0.0, 1.0), None),                 # 0.31 m from the east wall at x = 5
    ((4.75, 0.0, 1.0), "outside arena"),      # 0.25 m from it: inside the 0.3 m clearance
    ((0.0, -3.5, 1.0), "outside arena"),
    ((0.0, 0.0, 0.0), "not above the floor"),
    ((0.0, 0.0, 2.75), "too close to the ceiling"),
    ((0.0, 0.0, 3.2), "above the ceiling"),
    ((2.0, 0.0, 1.0), "inside obstacle 'b'"),
    ((2.75, 0.0, 1.0), "inside obstacle 'b'"),  # 0.25 m off its east face
    ((2.85, 0.0, 1.0), None),                    # 0.35 m off it
    ((2.0, 0.0, 2.25), "inside obstacle 'b'"),   # 0.25 m above its top
    ((2.0, 0.0, 2.4), None),
])
def test_point_problem_keeps_the_clearance_from_walls_ceiling_floor_and_boxes(point, fragment):
    why = point_problem(ARENA, point)
    assert (why is None) == (fragment is None), why
    if fragment is not None:
        assert fragment in why


def test_a_leg_through_a_box_is_found_between_good_waypoints():
    legs = np.array([[0.0, 0.0, 1.0], [4.0, 0.0, 1.0]])  # both ends free, the middle crosses the box at x = 2
    why = path_problem(ARENA, legs)
    assert why is not None and "leg from point 1 to point 2" in why and "'b'" in why
    assert path_problem(ARENA, np.array([[0.0, 0.0, 1.0], [4.0, 0.0, 2.5]])) is not None  # still clips it
    assert path_problem(ARENA, np.array([[0.0, 2.0, 1.0], [4.0, 2.0, 1.0]])) is None      # passes north of it


def test_circle_limits_are_the_speed_and_the_tilt_of_the_position_controller():
    lim = PositionControlParams()
    a_max = 9.80665 * math.tan(lim.max_tilt_rad)        # 6.87 m/s² at 35°
    # r = 1 m: ω = 2.6 needs 2.6 m/s and 6.76 m/s² (both within); 2.7 needs 7.29 m/s² > a_max; 3.5 needs 3.5 m/s
    assert 2.6**2 < a_max < 2.7**2
    assert shape_problem(Shape.CIRCLE, FlightParams(angular_rate_rad_s=2.6), ARENA) is None
    tilt = shape_problem(Shape.CIRCLE, FlightParams(angular_rate_rad_s=2.7), ARENA)
    assert tilt is not None and "7.29 m/s²" in tilt and "tilt limit" in tilt
    fast = shape_problem(Shape.CIRCLE, FlightParams(angular_rate_rad_s=3.5), ARENA)
    assert fast is not None and "3.50 m/s" in fast and "speed limit 3 m/s" in fast


def test_shapes_must_fit_the_free_space_at_their_altitude():
    # the circle runs one radius (1 m) east of the start: from x = -2 to x = 0, clear of the box at x = 1.5..2.5
    assert shape_problem(Shape.CIRCLE, FlightParams(radius_m=1.0), ARENA) is None
    wide = shape_problem(Shape.CIRCLE, FlightParams(radius_m=1.9, angular_rate_rad_s=0.2), ARENA)
    assert wide is not None and "inside obstacle 'b'" in wide   # reaches x = 1.8 > 1.5 - 0.3
    over = shape_problem(Shape.CIRCLE, FlightParams(radius_m=1.9, angular_rate_rad_s=0.2, altitude_m=2.5), ARENA)
    assert over is None                                          # flies over the 2 m box with 0.5 m to spare
    assert "--altitude 2.8" in shape_problem(Shape.HOVER, FlightParams(altitude_m=2.8), ARENA)
    # the step runs along +x from x = -2: 3.1 m ends at 1.1 (0.4 m off the box), 3.4 m at 1.4 (0.1 m off it)
    assert shape_problem(Shape.STEP, FlightParams(step_m=3.1), ARENA) is None
    step = shape_problem(Shape.STEP, FlightParams(step_m=3.4), ARENA)
    assert step is not None and "3.4 m step" in step and "'b'" in step
