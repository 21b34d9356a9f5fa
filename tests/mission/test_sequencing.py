"""LDC 2021 landing-sequence selection: exact DP against brute force, greedy's loss, the budget, the landing
probability against Monte Carlo, and leg times against the trapezoid closed form."""

import itertools
import math

import numpy as np
import pytest

from uavgnc.core.known_map import KnownMap, MapBox
from uavgnc.harness.world_knowledge import known_map
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.sequencing import (
    LandingModelParams,
    TravelParams,
    best_sequence,
    greedy_order,
    held_karp,
    landing_probability,
    pad_probabilities,
    rewards_from_string,
    travel_times,
)

FIELD = ((-10.0, -5.0, 0.0), (10.0, 5.0, 3.0))


@pytest.fixture(scope="module")
def ldc():
    km = known_map(load_arena("ldc2021"))
    return km, travel_times(km)


def _brute_force(values, time_s, budget):
    """Every permutation of every subset of 1..n: (best value, least time among the best)."""
    n = len(values)
    best = (0.0, 0.0)
    for k in range(1, n + 1):
        for perm in itertools.permutations(range(1, n + 1), k):
            t = time_s[0, perm[0]] + sum(time_s[a, b] for a, b in itertools.pairwise(perm))
            if t > budget:
                continue
            v = sum(values[i - 1] for i in perm)
            if v > best[0] + 1e-9 or (abs(v - best[0]) <= 1e-9 and t < best[1]):
                best = (v, t)
    return best


def _random_instance(rng, n):
    """Points in a 20 × 10 m field, asymmetric times (distance / speed + landing + noise), some zero values."""
    xy = rng.uniform([-10, -5], [10, 5], size=(n + 1, 2))
    dist = np.linalg.norm(xy[:, None] - xy[None], axis=2)
    time_s = dist / 0.5 + 20.0 + rng.uniform(0, 5, size=(n + 1, n + 1))
    np.fill_diagonal(time_s, 0.0)
    values = rng.integers(0, 10, size=n) * rng.uniform(0.6, 1.0, size=n)
    budget = rng.uniform(0.2, 0.8) * time_s.sum() / n
    return values, time_s, budget


def _time_of(order, time_s):
    return sum(time_s[a, b] for a, b in itertools.pairwise((0, *order)))


def test_held_karp_equals_brute_force_on_random_instances():
    rng = np.random.default_rng(20210915)
    for trial in range(24):
        values, time_s, budget = _random_instance(rng, 6 + trial % 2)
        order, value, t = held_karp(values, time_s, budget)
        bv, bt = _brute_force(values, time_s, budget)
        assert value == pytest.approx(bv, abs=1e-9) and t == pytest.approx(bt, abs=1e-9), trial
        assert len(set(order)) == len(order) and _time_of(order, time_s) == pytest.approx(t)
        assert sum(values[i - 1] for i in order) == pytest.approx(value) and t <= budget


def test_held_karp_equals_brute_force_on_seven_ldc_pads(ldc):
    km, _ = ldc
    pads = (2, 3, 4, 6, 7, 9, 10)
    tt = travel_times(km, pads, start_xyz=(-1.2, 1.0, 1.5))
    rewards = rewards_from_string("5273918456")
    p = pad_probabilities(km, pads)
    values = np.array([rewards[i] * p[i] for i in pads])
    for budget in (120.0, 200.0, 260.0):
        seq = best_sequence(tt, rewards, p, budget, reserve_s=30.0)
        bv, bt = _brute_force(values, tt.time_s, budget - 30.0)
        assert seq.expected_score == pytest.approx(bv) and seq.predicted_time_s == pytest.approx(bt)


def test_greedy_ratio_loses_on_a_case_built_for_it():
    # Points on a line, time = |Δx| [s]: start 0, A at −1 (value 2), B at +3 (5), C at +4 (5); budget 4.5 s.
    # Greedy by value/time from 0: A 2/1 = 2, B 5/3 ≈ 1.67, C 5/4 = 1.25 → A (t = 1); from −1, B costs 4 and C
    # 5: both exceed the 3.5 s left → greedy scores 2. By hand, the feasible orders (t ≤ 4.5): A (1), B (3),
    # C (4), B→C (3 + 1 = 4); A→B = 5, B→A = 7, C→B = 5 are too long → optimum B→C, value 10, time 4.
    x = np.array([0.0, -1.0, 3.0, 4.0])
    time_s = np.abs(x[:, None] - x[None])
    values = [2.0, 5.0, 5.0]
    assert greedy_order(values, time_s, 4.5, "ratio") == ((1,), 2.0, 1.0)
    assert held_karp(values, time_s, 4.5) == ((2, 3), 10.0, 4.0)


def test_greedy_highest_loses_on_a_case_built_for_it():
    # Start 0, H at −4 (value 5), a, b, c at 1, 2, 3 (value 2 each), time = |Δx|, budget 4: highest first takes H
    # (t = 4) and nothing fits after → 5. By hand: a→b→c takes 1 + 1 + 1 = 3 s for 6; any set with H costs ≥ 4
    # for H alone (then ≥ 5 more for anything else) → optimum a→b→c, value 6, time 3.
    x = np.array([0.0, -4.0, 1.0, 2.0, 3.0])
    time_s = np.abs(x[:, None] - x[None])
    values = [5.0, 2.0, 2.0, 2.0]
    assert greedy_order(values, time_s, 4.0, "highest") == ((1,), 5.0, 4.0)
    assert held_karp(values, time_s, 4.0) == ((2, 3, 4), 6.0, 3.0)


def test_budget_is_respected_and_binds_on_ldc2021(ldc):
    km, tt = ldc
    assert not tt.unreachable and np.all(np.isfinite(tt.time_s[:, 1:]))
    rewards = rewards_from_string("5273918406")
    p = pad_probabilities(km)
    previous = -1.0
    for budget in (60.0, 150.0, 250.0, 400.0, 1200.0):
        seq = best_sequence(tt, rewards, p, budget, reserve_s=60.0)
        assert seq.predicted_time_s <= budget - 60.0
        assert sum(seq.leg_times_s) == pytest.approx(seq.predicted_time_s)
        assert _time_of([tt.index(i) for i in seq.order], tt.time_s) == pytest.approx(seq.predicted_time_s)
        assert [leg.pad for leg in seq.legs] == list(seq.order)
        assert seq.expected_score >= previous  # more battery never scores less
        assert 9 not in seq.order  # zero reward: never worth a landing
        previous = seq.expected_score
        for method in ("greedy-ratio", "greedy-highest"):
            greedy = best_sequence(tt, rewards, p, budget, reserve_s=60.0, method=method)
            assert greedy.predicted_time_s <= budget - 60.0 and greedy.expected_score <= seq.expected_score + 1e-9
    assert best_sequence(tt, rewards, p, 60.0, reserve_s=60.0).order == ()
    # a full battery lands on all nine rewarded pads; the expected score is Σ r p over them
    assert len(seq.order) == 9 and seq.expected_score == pytest.approx(sum(rewards[i] * p[i] for i in p))


def test_landing_probability_matches_monte_carlo():
    q = LandingModelParams()
    rng = np.random.default_rng(7)
    n = 200_000
    feet = np.array([[sx * q.gear_half_x_m, sy * q.gear_half_y_m] for sx in (-1, 1) for sy in (-1, 1)])
    for sigma, rho in ((0.158, 1.0), (0.25, 0.85), (0.4, 1.0)):
        centre = rng.normal(0.0, sigma, size=(n, 2))
        inside = np.all(np.abs(centre[:, None, :] + feet[None]) <= q.pad_size_m / 2, axis=(1, 2))
        valid = inside & (rng.uniform(size=n) < rho)
        mc = valid.mean()
        model = landing_probability(q.pad_size_m / 2 - q.gear_half_x_m, q.pad_size_m / 2 - q.gear_half_y_m, sigma, rho)
        assert abs(model - mc) < 4 * math.sqrt(mc * (1 - mc) / n) + 1e-4, (sigma, model, mc)


def test_pad_probabilities_rank_box_and_wall_pads_lower(ldc):
    km, _ = ldc
    q = LandingModelParams()
    p = pad_probabilities(km, params=q)
    m = (0.5 - q.gear_half_x_m, 0.5 - q.gear_half_y_m)
    floor_sigma = math.hypot(q.sigma_align_m, q.sigma_loc_m)
    floor = math.erf(m[0] / (floor_sigma * math.sqrt(2))) * math.erf(m[1] / (floor_sigma * math.sqrt(2)))
    assert p[5] == pytest.approx(floor)  # an open floor pad
    box_sigma = math.sqrt(floor_sigma**2 + q.sigma_box_m**2)
    box = math.erf(m[0] / (box_sigma * math.sqrt(2))) * math.erf(m[1] / (box_sigma * math.sqrt(2)))
    assert p[7] == pytest.approx(box * q.box_reliability) and p[10] == pytest.approx(p[7])
    assert p[7] < p[3] < p[5]  # pad 3 is 0.5 m from the south net


def _open_field(*boxes):
    markers = {1: (-5.0, 0.0, 0.0), 2: (5.0, 0.0, 0.0)}
    return KnownMap(*FIELD, boxes, markers, (-5.0, 0.0, 0.0))


def test_straight_free_leg_matches_the_trapezoid_closed_form():
    p = TravelParams()
    leg = travel_times(_open_field(), params=p).legs[(1, 2)]
    v, a, vz, az = p.v_max_m_s, p.a_max_m_s2, p.v_z_m_s, p.a_z_m_s2
    assert leg.length_m == pytest.approx(10.0)
    assert leg.cruise_s == pytest.approx(10.0 / v + v / a)  # L ≥ v²/a: trapezoid
    assert leg.climb_s == pytest.approx(1.5 / vz + vz / az)  # 0 → 1.5 m
    assert leg.descent_s == pytest.approx(2 * math.sqrt(0.5 / az))  # 1.5 → 1.0 m < v²/a: triangle, t = 2√(d/a)
    assert leg.takeoff_s == p.rearm_s
    assert leg.landing_s == pytest.approx(p.align_s + 1.0 / p.land_speed_m_s + p.touchdown_s)
    one = travel_times(_open_field(), params=TravelParams(hover_at_corners=False)).legs[(1, 2)]
    assert one.climb_s + one.cruise_s + one.descent_s == pytest.approx(12.0 / v + v / a)  # 1.5 + 10 + 0.5 m
    first = travel_times(_open_field(), start_xyz=(-5.0, 0.0, 1.5)).legs[(0, 2)]  # hovering: no take-off
    assert first.takeoff_s == 0.0 and first.climb_s == 0.0 and first.cruise_s == pytest.approx(leg.cruise_s)


def test_a_leg_around_a_tall_box_is_longer_and_a_low_box_is_flown_over():
    wall = MapBox((0.0, 0.0), (0.4, 6.0), 3.0)  # x ∈ [−0.2, 0.2], y ∈ [−3, 3]
    straight = travel_times(_open_field()).legs[(1, 2)]
    around = travel_times(_open_field(wall)).legs[(1, 2)]
    # the path crosses x = 0 outside the inflated wall, |y| > 3 + 0.45 (less one 0.1 m cell): ≥ 2·hypot(5, 3.35)
    assert 2 * math.hypot(5.0, 3.35) < around.length_m < 2 * math.hypot(5.0, 3.45) + 0.5
    assert around.total_s > straight.total_s + (around.length_m - 10.0) / TravelParams().v_max_m_s
    low = travel_times(_open_field(MapBox((0.0, 0.0), (0.4, 6.0), 0.7))).legs[(1, 2)]
    assert low.length_m == pytest.approx(10.0)


def test_ldc2021_box_pads_set_the_cruise_altitude(ldc):
    _, tt = ldc
    leg = tt.legs[(tt.index(7), tt.index(10))]
    assert leg.cruise_altitude_m == pytest.approx(2.6)  # pad 10 top 2.0 m + 1 m approach, capped at 3.0 − 0.4 m
    assert leg.waypoints[0, 2] == pytest.approx(0.702) and leg.waypoints[-1, 2] == pytest.approx(2.6)
    p = TravelParams()
    assert leg.landing_s == pytest.approx(p.align_s + (2.6 - 2.002) / p.land_speed_m_s + p.touchdown_s)
    low = tt.legs[(tt.index(4), tt.index(5))]
    assert low.cruise_altitude_m == pytest.approx(1.5)


def test_rewards_from_string_and_bad_inputs():
    assert rewards_from_string("5273918406") == {1: 5, 2: 2, 3: 7, 4: 3, 5: 9, 6: 1, 7: 8, 8: 4, 9: 0, 10: 6}
    with pytest.raises(ValueError, match="digits"):
        rewards_from_string("52a")
    with pytest.raises(ValueError, match="not markers"):
        travel_times(_open_field(), pad_ids=[3])
    with pytest.raises(ValueError, match="method"):
        best_sequence(travel_times(_open_field()), {1: 1}, {1: 1.0}, 100.0, method="random")


def test_a_pad_inside_a_box_clearance_is_unreachable_and_skipped():
    tall = MapBox((5.0, 1.0), (1.0, 1.0), 3.0)  # pad 2 is 0.3 m from its side: inside the 0.45 m clearance
    km = KnownMap(*FIELD, (tall,), {1: (-5.0, 0.0, 0.0), 2: (5.0, 0.2, 0.0)}, (-5.0, 0.0, 0.0))
    tt = travel_times(km)
    assert math.isinf(tt.time_s[0, 2]) and (0, 2) in tt.unreachable and (1, 2) in tt.unreachable
    assert (2, 1) in tt.unreachable and np.isfinite(tt.time_s[0, 1])
    seq = best_sequence(tt, {1: 1, 2: 9}, {1: 1.0, 2: 1.0}, 1200.0)
    assert seq.order == (1,)
