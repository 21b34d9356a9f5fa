"""The LDC 2021 referee (ARENAS.md "LDC 2021"): each rule on hand-made landings, then the observer in closed loop.

Reward string of the tests: "5273918406" → pad 1: 5, 2: 2, 3: 7, 4: 3, 5: 9, 6: 1, 7: 8, 8: 4, 9: 0, 10: 6 (sum 45).
Pads of the built-in ldc2021 arena: 3 at (2.5, −4.5) on the floor, 4 at (−1.0, −3.5), 7 on the 0.7 m box at
(0.5, 3.0), 10 on the 2.0 m box at (1.0, −1.0).
"""

import json
import math

import numpy as np
import pytest

from uavgnc.harness.ldc2021_referee import (
    LandingObservation,
    Ldc2021Observer,
    Ldc2021Referee,
    Ldc2021Rules,
    RoundFacts,
    RunFigures,
    contest_score,
    pads_from_arena,
)
from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.flights import FlightParams, ScriptedFlight, Shape
from uavgnc.sim.vehicles import vehicle_spec

REWARD = "5273918406"
ARENA = load_arena("ldc2021")
PADS = pads_from_arena(ARENA)


def feet(cx, cy, z=0.0, half=(0.10, 0.12)):
    """The four feet of a level ROG-2 (foot half-spacing 0.10 × 0.12 m) centred at (cx, cy), at height z."""
    hx, hy = half
    return np.array([[cx + hx, cy - hy, z], [cx + hx, cy + hy, z], [cx - hx, cy + hy, z], [cx - hx, cy - hy, z]])


def land(t, points, **kw):
    return LandingObservation(t, np.asarray(points, float), **kw)


def facts(**kw):
    base = {"picture_time_s": 60.0, "picture_readable": True, "reward_read": REWARD}
    return RoundFacts(PADS, REWARD, **{**base, **kw})


def score(observations, rules=None, **kw):
    return Ldc2021Referee(rules).score_round(facts(**kw), observations)


def test_pads_of_the_arena_carry_their_aruco_number_and_surface_height():
    by_name = {p.name: p for p in PADS}
    assert len(PADS) == 10 and sorted(p.number for p in PADS) == list(range(1, 11))
    assert by_name["7"].top_z == pytest.approx(0.7) and by_name["7"].center_xy == pytest.approx((0.5, 3.0))
    assert by_name["10"].top_z == pytest.approx(2.0) and by_name["3"].top_z == 0.0
    assert all(p.side_m == 1.0 for p in PADS)


def test_four_feet_inside_is_valid_with_the_offset_of_the_footprint_centre():
    sheet = score([land(100.0, feet(2.5 + 0.2, -4.5 - 0.1))])
    (rec,) = sheet.landings
    assert rec.valid and rec.pad == "3" and rec.reason is None
    assert rec.offset_xy_m == pytest.approx((0.2, -0.1), abs=1e-12)
    assert rec.points == 7 and sheet.score == 7  # digit 3 of 5273918406
    assert sheet.max_achievable == 45 and sheet.landings_attempted == 1 and sheet.landings_valid == 1


def test_one_foot_outside_the_square_is_invalid():
    p = feet(2.5 + 0.35, -4.5)  # front feet at x = 2.95, inside the edge at 3.0
    p[0, 0] = 3.01  # one foot 1 cm past the east edge
    sheet = score([land(100.0, p)])
    (rec,) = sheet.landings
    assert not rec.valid and rec.pad == "3" and rec.points == 0 and sheet.score == 0
    assert rec.reason == "1 of 4 contact points outside pad 3"
    p[0, 0] = 2.999  # back inside: valid
    assert score([land(100.0, p)]).score == 7


def test_no_foot_on_any_pad_is_invalid_and_names_no_pad():
    (rec,) = score([land(100.0, feet(0.0, -3.0))]).landings
    assert not rec.valid and rec.pad is None and rec.offset_xy_m is None


def test_a_pad_scored_twice_counts_once():
    sheet = score([land(100.0, feet(2.5, -4.5)), land(200.0, feet(-1.0, -3.5)), land(300.0, feet(2.6, -4.4))])
    assert sheet.score == 7 + 3
    assert sheet.landings_valid == 3 and [r.points for r in sheet.landings] == [7, 3, 0]
    assert sheet.landings[2].repeat and sheet.landings[2].valid
    assert sheet.sequence == ("3", "4")  # none declared: the scored pads in order


def test_a_crash_ends_the_round_landings_before_it_count():
    obs = [land(100.0, feet(2.5, -4.5)), land(200.0, feet(-1.0, -3.5))]
    sheet = score(obs, crash_time_s=150.0, crash_with="net:south")
    assert sheet.crashed and sheet.score == 7
    assert sheet.landings_attempted == 1 and sheet.landings_valid == 1
    assert not sheet.landings[1].valid and sheet.landings[1].reason == "after the crash (net:south)"


def test_nothing_counts_after_the_battery_is_empty():
    obs = [land(100.0, feet(2.5, -4.5)), land(1250.0, feet(-1.0, -3.5))]
    sheet = score(obs, battery_empty_s=1200.0)
    assert sheet.score == 7 and not sheet.crashed
    assert sheet.landings[1].reason == "after the battery ran out"


@pytest.mark.parametrize(("t_picture", "readable", "expected"), [
    (1800.0, True, 7),  # just within the 30 minutes
    (1800.5, True, 0),  # too late: no landing scores
    (60.0, False, 0),  # unreadable picture
    (None, False, 0),  # no picture
])
def test_the_picture_counts_only_if_readable_within_30_minutes(t_picture, readable, expected):
    sheet = score([land(1900.0, feet(2.5, -4.5))], picture_time_s=t_picture, picture_readable=readable)
    assert sheet.score == expected
    assert sheet.picture_time_s == t_picture and sheet.picture_readable == (readable and t_picture is not None)
    if not expected:
        assert sheet.landings[0].reason == "no readable reward picture within the deadline"


def test_the_picture_deadline_is_a_rule_parameter():
    obs = [land(700.0, feet(2.5, -4.5))]
    assert score(obs, Ldc2021Rules(picture_deadline_s=600.0), picture_time_s=650.0).score == 0
    assert score(obs, Ldc2021Rules(picture_deadline_s=700.0), picture_time_s=650.0).score == 7


def test_landings_before_the_picture_do_not_score_unless_the_rules_say_so():
    obs = [land(30.0, feet(2.5, -4.5)), land(90.0, feet(-1.0, -3.5))]
    sheet = score(obs, picture_time_s=60.0)
    assert sheet.score == 3 and sheet.landings[0].reason == "before the reward picture was sent"
    assert score(obs, Ldc2021Rules(landings_before_picture_count=True), picture_time_s=60.0).score == 7 + 3


def test_a_box_pad_counts_with_the_feet_on_the_box_top():
    assert score([land(100.0, feet(0.5, 3.0, z=0.7))]).score == 8  # pad 7 on the 0.7 m box
    assert score([land(100.0, feet(1.1, -1.05, z=2.0))]).score == 6  # pad 10 on the 2.0 m box
    below = feet(1.0, -1.0, z=2.0)
    below[3] = (0.5, -1.5, 0.0)  # a foot at the box's corner but on the floor, 2 m below the pad
    (rec,) = score([land(100.0, below)]).landings
    assert not rec.valid and rec.pad == "10" and rec.reason == "1 of 4 contact points outside pad 10"
    (rec,) = score([land(100.0, feet(0.5, 3.0, z=0.0))]).landings  # pad 7's square, but at floor height
    assert not rec.valid and rec.pad is None


def test_a_declared_sequence_is_flown_in_order_skipping_allowed():
    obs = [land(100.0, feet(-1.0, -3.5)), land(200.0, feet(2.5, -4.5)), land(300.0, feet(-1.2, 1.0)),
           land(400.0, feet(0.5, 3.0, z=0.7))]
    sheet = score(obs, sequence=("3", "4", "7"))
    # 4 scores (3 skipped), 3 is then behind in the sequence, 5 is not in it, 7 comes after 4
    assert [r.points for r in sheet.landings] == [3, 0, 0, 8] and sheet.score == 11
    assert sheet.landings[1].reason == "pad 3 is out of the sequence order"
    assert sheet.landings[2].reason == "pad 5 is not in the landing sequence"
    assert sheet.sequence == ("3", "4", "7")
    assert score(obs, Ldc2021Rules(follow_sequence=False), sequence=("3", "4", "7")).score == 3 + 7 + 9 + 8


def test_a_landing_needs_all_feet_and_only_the_feet_and_the_vehicle_disarmed_at_rest():
    p = feet(2.5, -4.5)
    (rec,) = score([land(100.0, p[:3], legs_in_contact=3)]).landings
    assert not rec.valid and rec.reason == "resting on 3 of 4 feet"
    (rec,) = score([land(100.0, p, other_contacts=("uav:body",))]).landings
    assert not rec.valid and rec.reason.startswith("not on its gear")
    sheet = score([land(100.0, p, armed=True), land(110.0, p, at_rest=False)])
    assert sheet.landings == () and sheet.landings_attempted == 0


def test_the_contest_is_the_best_three_of_four_rounds():
    assert contest_score([10, 3, 25, 7]) == 42
    assert contest_score([5, 9]) == 14
    assert contest_score([10, 3, 25, 7], best=2) == 35


def test_the_score_sheet_is_strict_json_with_the_run_figures():
    figures = RunFigures(battery_used=0.4, duration_s=900.0, loc_rmse_horizontal_m=math.nan, real_time_factor=3.0)
    sheet = Ldc2021Referee().score_round(facts(), [land(100.0, feet(2.7, -4.6))], figures)
    d = json.loads(json.dumps(sheet.to_dict(), allow_nan=False))
    assert set(d) == {"score", "max_achievable", "landings_attempted", "landings_valid", "landings", "crashed",
                      "picture_readable", "picture_time_s", "reward_true", "reward_read", "sequence", "battery_used",
                      "duration_s", "loc_rmse_horizontal_m", "real_time_factor"}
    assert d["loc_rmse_horizontal_m"] is None and d["battery_used"] == 0.4 and d["duration_s"] == 900.0
    assert d["landings"][0]["offset_xy_m"] == pytest.approx([0.2, -0.1])
    assert d["landings"][0]["pad"] == "3" and d["sequence"] == ["3"]


# --- the observer in closed loop --------------------------------------------------------------------------------
@pytest.mark.parametrize(("pad", "points", "surface"), [("1", 5, "floor"), ("10", 6, "obstacle:b5")])
def test_the_observer_records_one_landing_per_touchdown_not_the_start(pad, points, surface):
    """Take off from a pad (1 on the floor, 10 on the 2 m box), hover, land, disarm: one valid landing on it."""
    vehicle = vehicle_spec("rog2")
    flight = ScriptedFlight(Shape.TAKEOFF_LAND, FlightParams(hold_s=1.0, altitude_m=1.0), 1.0)
    start = ARENA.pad(pad)
    loop = ClosedLoop(ARENA, vehicle, flight, LoopParams(duration_s=25.0), start_xy=tuple(start.center_xy))
    observer = Ldc2021Observer(loop, PADS, REWARD)
    observer.picture_sent(0.5, True, REWARD)
    result = loop.run()
    sheet = observer.score_sheet(result, loc_rmse_horizontal_m=0.0)
    assert not result.crashed and len(observer.observations) == 1
    (rec,) = sheet.landings
    assert rec.valid and rec.pad == pad and rec.points == points and sheet.score == points
    assert math.hypot(*rec.offset_xy_m) < 0.05
    (obs,) = observer.observations
    assert obs.legs_in_contact == 4 and set(obs.touching) == {surface}
    np.testing.assert_allclose(obs.points_m[:, 2], start.z, atol=1e-3)
    # battery: at hover the drain is 1/1200 per second (20 min, Table 2.4); airborne time from the trace
    a = result.trace.arrays()
    airborne_s = float(np.sum(a["position"][:, 2] > a["position"][0, 2] + 0.02)) / loop.loop.truth_rate_hz
    assert sheet.battery_used == pytest.approx(airborne_s / 1200.0, rel=0.3)
    assert sheet.duration_s == result.simulated_s and sheet.real_time_factor > 0


def test_the_observer_records_the_crash_that_ends_the_round():
    """Starting with the rotor discs inside the 2 m box b5 (its west face at x = 0.5): a crash on the first step."""
    flight = ScriptedFlight(Shape.HOVER, FlightParams(), 5.0)
    loop = ClosedLoop(ARENA, vehicle_spec("rog2"), flight, LoopParams(duration_s=5.0), start_xy=(0.3, -1.0))
    observer = Ldc2021Observer(loop, PADS, REWARD)
    result = loop.run()
    sheet = observer.score_sheet(result)
    assert observer.crash is not None and observer.crash.other == "obstacle:b5"
    assert sheet.crashed and sheet.score == 0 and sheet.landings_attempted == 0
    assert observer.facts().crash_time_s == pytest.approx(0.004)
