"""The LDC 2021 round in the closed loop (issue 12): the round facts, bad round input, and a shortened round
(one rewarded pad) flown end to end and scored by the referee."""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import pytest

from uavgnc.harness.ldc2021_round import ROBOT_IDS, RoundError, draw_round, region_is_free, round_arena
from uavgnc.harness.ldc2021_run import Ldc2021RunParams, build_ldc2021_round
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.ldc2021 import Ldc2021Params


@pytest.fixture(scope="module")
def arena():
    return load_arena("ldc2021")


def test_round_draws_are_seeded_and_follow_the_rules(arena):
    a, b = draw_round(arena, 5), draw_round(arena, 5)
    assert a == b
    for seed in range(20):
        r = draw_round(arena, seed)
        assert len(set(r.robot_ids)) == 3 and set(r.robot_ids) <= set(ROBOT_IDS)
        assert set(r.collaborative_ids) < set(r.robot_ids) and r.intruder_id not in r.collaborative_ids
        assert len(r.reward) == 10 and r.reward.isdigit()
        assert r.takeoff_pad in {p.name for p in arena.pads}
        for i, reg in enumerate(r.regions):  # on free floor, apart from each other
            assert region_is_free(arena, reg, r.regions[:i])
    world = round_arena(arena, draw_round(arena, 3))
    intruder = [rb for rb in world.robots if rb.label]
    assert len(intruder) == 1 and intruder[0].label == draw_round(arena, 3).reward
    pad = world.pad(draw_round(arena, 3).takeoff_pad)
    assert world.start_position == (pad.center_xy[0], pad.center_xy[1], pad.z)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"takeoff_pad": "11"}, "round.takeoff_pad"),
    ({"reward": "12345"}, "round.reward"),
    ({"reward": "12345678x0"}, "round.reward"),
    ({"collaborative_ids": (20, 21)}, "round.collaborative_ids"),
    ({"collaborative_ids": (22, 22)}, "round.collaborative_ids"),
])
def test_bad_round_facts_name_the_field(arena, kwargs, field):
    with pytest.raises(RoundError, match=field.replace(".", r"\.")):
        draw_round(arena, 0, **kwargs)


def test_a_round_needs_three_robots(arena):
    with pytest.raises(RoundError, match=r"arena\.robots"):
        draw_round(dataclasses.replace(arena, robots=arena.robots[:2]), 0)


def test_shortened_round_reads_the_reward_and_lands_on_the_one_rewarded_pad(arena):
    """Seed 0 (take-off on pad 7, on its 0.7 m box), only pad 5 rewarded: the drone finds the intruder, reads
    its string from the down camera, chooses [5] and lands there; the referee scores it."""
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    rnd_reward = "0000700000"
    built = build_ldc2021_round(arena, 0, Ldc2021RunParams(duration_s=150.0, reward=rnd_reward))
    _, sheet, metrics = built.fly()
    assert not sheet.crashed
    assert sheet.picture_readable and sheet.reward_read == rnd_reward
    assert sheet.picture_time_s < 120.0
    assert list(sheet.sequence) == ["5"]
    assert sheet.landings_valid == sheet.landings_attempted == 1
    assert sheet.score == sheet.max_achievable == 7
    assert [t.state for t in built.mission.transitions][-1] == "end"
    assert metrics["loc_rmse_horizontal_m"] < 0.15


def test_shortened_round_on_an_arena_file_we_did_not_ship():
    """examples/arenas/ldc2021_warehouse.yaml (six other boxes, pads 4 and 9 on 1.0 m and 1.5 m boxes, the PTZ
    mid-south): the mission reads it all from the file; only pad 4 (on its 1.0 m box) is rewarded."""
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    path = Path(__file__).resolve().parents[2] / "examples" / "arenas" / "ldc2021_warehouse.yaml"
    built = build_ldc2021_round(load_arena(str(path)), 0, Ldc2021RunParams(duration_s=90.0, reward="0009000000"))
    _, sheet, _ = built.fly()
    assert not sheet.crashed and sheet.picture_readable and sheet.reward_read == "0009000000"
    assert list(sheet.sequence) == ["4"] and sheet.landings_valid == sheet.landings_attempted == 1
    assert sheet.score == 9
    (landing,) = sheet.landings
    assert landing.pad == "4" and max(map(abs, landing.offset_xy_m)) < 0.2  # ROG-2's feet lie 0.156 m from its centre


def test_a_lost_localization_is_a_failsafe_landing_where_the_drone_is(arena):
    """With the loss threshold set below the marker-map KF's σ in flight (≈ 0.06–0.54 m over normal rounds;
    the default 1.0 m), the mission declares the localization lost right after take-off and lands in place."""
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    params = Ldc2021RunParams(duration_s=20.0, mission=Ldc2021Params(loc_lost_sigma_m=0.02))
    built = build_ldc2021_round(arena, 0, params)
    result, sheet, _ = built.fly()
    states = [(t.state, t.reason) for t in built.mission.transitions]
    assert states[-1][0] == "failsafe" and states[-1][1].startswith("localization lost"), states
    assert not sheet.crashed
    z = result.trace.arrays()["position"][:, 2]
    assert z[-1] < z.max() - 0.5  # it came down
