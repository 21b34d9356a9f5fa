"""LDC 2021 referee (ARENAS.md "LDC 2021", thesis §4.3): the only code that reads ground truth to score a round.

The rules, as ARENAS.md and §4.3 state them ("within 30 minutes find the intruder and send a readable picture of
the reward string to the ground station; then choose a landing sequence and land on the pads in that order, each
pad scoring at most once, within the battery endurance"; "the landing was considered valid if all the UAV contact
points with the ground were inside the 1 m × 1 m square"):

* a *landing* is the vehicle disarmed and at rest; it is valid iff it rests on all its feet, no other part
  touches anything, and every gear contact point lies inside one pad's square in xy and on that pad's surface
  height (a foot on the floor next to a pad on a box is not on the pad); pads on boxes count like floor pads;
* the pad's reward (digit i of the intruder's string for the pad with ArUco i) scores once: another valid landing
  on a scored pad is a repeat worth 0;
* a readable picture of the reward string counts only if sent within ``picture_deadline_s`` (1800 s) of the round
  start; the sequence is chosen *after* the picture (§4.3: "At this point, the sequence of landing spots ... had
  to be selected. After having determined the sequence, the drone had to reach and land"), so landings before a
  counted picture do not score (``landings_before_picture_count`` changes that);
* with a declared sequence, a landing scores only on a pad further down the sequence than the last scored one
  (skipping a pad is allowed, going back or landing on a pad not in it is not: ``follow_sequence``);
* a crash (net, obstacle side, pole, hard floor impact: ``sim.engine``'s classification) ends the round: landings
  before it count, nothing at or after it; the flight ends when the battery is empty: nothing after it counts;
* score = sum of the scored rewards; max achievable = sum of the ten digits; the contest = best three of four
  rounds (``contest_score``).

The pure part (``Ldc2021Rules``, ``Ldc2021Referee.score_round``) takes the round facts and the landing
observations; the plumbing (``Ldc2021Observer``) watches a ``harness.loop.ClosedLoop`` at the truth rate and
records one observation per disarmed-at-rest episode, the first crash and the battery use.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavgnc.core.clock import us_to_seconds
from uavgnc.core.messages import ContactEvent, Odometry
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.harness.loop import ClosedLoop, RunResult, Topics
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.markers import parse_marker

Array = NDArray[np.float64]

__all__ = [
    "LandingObservation", "LandingRecord", "Ldc2021Observer", "Ldc2021Referee", "Ldc2021Rules", "ObserverParams",
    "PadSquare", "RoundFacts", "RunFigures", "ScoreSheet", "contest_score", "pads_from_arena",
]


# --- rules (pure) -------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Ldc2021Rules:
    """The LDC 2021 rule parameters (ARENAS.md, thesis §4.3)."""

    picture_deadline_s: float = unit("s", 1800.0, "a readable reward picture counts if sent within this of the start")
    landings_before_picture_count: bool = unit("", False, "landings before a counted picture score too")
    follow_sequence: bool = unit("", True, "with a declared sequence, landings score only in its order")
    pad_height_tolerance_m: float = unit("m", 0.03, "a contact point is on a pad's surface within this height")
    best_rounds: int = unit("", 3, "rounds that count in the contest (of four)")

    def __post_init__(self) -> None:
        check_positive("Ldc2021Rules", picture_deadline_s=self.picture_deadline_s,
                       pad_height_tolerance_m=self.pad_height_tolerance_m, best_rounds=self.best_rounds)


@dataclass(frozen=True)
class PadSquare:
    """A landing pad as the referee sees it: ArUco ``number`` (its reward digit), centre [m], surface height [m]
    (0 on the floor, the box height on a box), side [m]."""

    name: str
    number: int
    center_xy: tuple[float, float]
    top_z: float = 0.0
    side_m: float = 1.0

    def __post_init__(self) -> None:
        check_positive(f"PadSquare[{self.name}]", number=self.number, side_m=self.side_m)
        check_non_negative(f"PadSquare[{self.name}]", top_z=self.top_z)

    def holds(self, points_m: Array, height_tolerance_m: float) -> NDArray[np.bool_]:
        """(k,) True for each point (k × 3, map) inside the square in xy and on the pad's surface height."""
        p = np.asarray(points_m, dtype=float).reshape(-1, 3)
        half = self.side_m / 2
        return ((np.abs(p[:, 0] - self.center_xy[0]) <= half) & (np.abs(p[:, 1] - self.center_xy[1]) <= half)
                & (np.abs(p[:, 2] - self.top_z) <= height_tolerance_m))


def pads_from_arena(arena: ArenaSpec) -> tuple[PadSquare, ...]:
    """The arena's ArUco pads as ``PadSquare`` (number = ArUco id, the reward digit of the pad)."""
    out = []
    for pad in arena.pads:
        if pad.marker and parse_marker(pad.marker)[0] == "aruco":
            out.append(PadSquare(pad.name, int(parse_marker(pad.marker)[1]), (float(pad.center_xy[0]),
                                 float(pad.center_xy[1])), float(pad.z), float(pad.size)))
    return tuple(out)


@dataclass(frozen=True)
class LandingObservation:
    """The vehicle at one touchdown (ground truth).

    Attributes:
        t_s: time since the round start [s].
        points_m: (k, 3) gear contact points in ``map`` [m].
        touching: (k,) geom each point touches (``floor``, ``obstacle:b4``; for the record).
        armed: the commander's arming state.
        at_rest: speed and rate below the engine's resting thresholds.
        legs_in_contact: gear legs with at least one contact point; n_legs: legs of the vehicle.
        other_contacts: non-gear vehicle parts touching something (``uav:body``, ...).
    """

    t_s: float
    points_m: Array
    touching: tuple[str, ...] = ()
    armed: bool = False
    at_rest: bool = True
    legs_in_contact: int = 4
    n_legs: int = 4
    other_contacts: tuple[str, ...] = ()


@dataclass(frozen=True)
class RoundFacts:
    """What happened in a round besides the landings (times since the round start [s]).

    Attributes:
        pads: the pads (``pads_from_arena``).
        reward_true: the intruder's 10-digit string (digit i: pad with ArUco i).
        picture_time_s: when the reward picture reached the ground station (None: never sent).
        picture_readable: the judges can read the reward string in it.
        reward_read: the string the team read from it (None: none).
        sequence: the landing sequence the team declared (pad names; None: none declared).
        crash_time_s, crash_with: the first crash and the geom hit (None: no crash).
        battery_empty_s: when the battery ran out (None: it did not).
    """

    pads: tuple[PadSquare, ...]
    reward_true: str
    picture_time_s: float | None = None
    picture_readable: bool = False
    reward_read: str | None = None
    sequence: tuple[str, ...] | None = None
    crash_time_s: float | None = None
    crash_with: str | None = None
    battery_empty_s: float | None = None

    def __post_init__(self) -> None:
        if not (self.reward_true.isascii() and self.reward_true.isdigit()):
            raise ValueError(f"RoundFacts.reward_true must be a string of digits, got {self.reward_true!r}")
        numbers = [p.number for p in self.pads]
        if len(set(numbers)) != len(numbers) or max(numbers, default=0) > len(self.reward_true):
            raise ValueError(f"RoundFacts.pads: numbers {numbers} must be distinct and each have a digit in "
                             f"{self.reward_true!r}")
        names = {p.name for p in self.pads}
        if self.sequence is not None and not set(self.sequence) <= names:
            raise ValueError(f"RoundFacts.sequence names unknown pads: {sorted(set(self.sequence) - names)}")

    def reward(self, pad: PadSquare) -> int:
        return int(self.reward_true[pad.number - 1])


@dataclass(frozen=True)
class RunFigures:
    """The run's figures the score sheet reports (from the harness)."""

    battery_used: float = math.nan  # fraction of the battery capacity used [-]
    duration_s: float = math.nan  # simulated time [s]
    loc_rmse_horizontal_m: float = math.nan  # map-frame localization RMSE (``localization_run._pose_metrics``)
    real_time_factor: float = math.nan


@dataclass(frozen=True)
class LandingRecord:
    """One judged landing: pad it was on (most contact points; None: no point on any pad), whether it counts
    (``reason`` says why not), the mean contact point's offset from that pad's centre [m], points scored, and
    ``repeat`` for a valid landing on an already scored pad (0 points)."""

    t_s: float
    pad: str | None
    valid: bool
    reason: str | None
    offset_xy_m: tuple[float, float] | None
    points: int
    repeat: bool = False


@dataclass(frozen=True)
class ScoreSheet:
    """A round's score sheet (``to_dict`` for metrics.json).

    ``landings_attempted`` counts the touchdowns before the round ended (crash, battery), ``landings_valid``
    those that count (repeats included); ``picture_readable`` is the judges' reading of the picture sent (False
    if none); ``sequence`` the declared one, or the scored pads in order when none was declared.
    """

    score: int
    max_achievable: int
    landings_attempted: int
    landings_valid: int
    landings: tuple[LandingRecord, ...]
    crashed: bool
    picture_readable: bool
    picture_time_s: float | None
    reward_true: str
    reward_read: str | None
    sequence: tuple[str, ...]
    battery_used: float
    duration_s: float
    loc_rmse_horizontal_m: float
    real_time_factor: float

    def to_dict(self) -> dict[str, object]:
        """Plain types (lists, dicts, floats, None for NaN) for ``metrics.json``."""
        def plain(v: object) -> object:
            if isinstance(v, float) and not math.isfinite(v):
                return None
            if isinstance(v, tuple):
                return [plain(x) for x in v]
            if isinstance(v, LandingRecord):
                return {k: plain(getattr(v, k)) for k in v.__dataclass_fields__}
            return v
        return {k: plain(getattr(self, k)) for k in self.__dataclass_fields__}


def contest_score(round_scores: Iterable[int], best: int = 3) -> int:
    """The contest result: the sum of the ``best`` highest round scores (LDC 2021: three of four)."""
    return int(sum(sorted(round_scores, reverse=True)[:best]))


class Ldc2021Referee:
    """Scores an LDC 2021 round from its facts and landing observations (``Ldc2021Rules``)."""

    def __init__(self, rules: Ldc2021Rules | None = None) -> None:
        self.rules = rules or Ldc2021Rules()

    def picture_counts(self, facts: RoundFacts) -> bool:
        """A readable picture sent within the deadline."""
        t = facts.picture_time_s
        return facts.picture_readable and t is not None and t <= self.rules.picture_deadline_s

    def end_of_round_s(self, facts: RoundFacts) -> tuple[float, str | None]:
        """When the round ended (crash or empty battery; inf: neither) and why."""
        ends = [(facts.crash_time_s, f"after the crash ({facts.crash_with or 'contact'})"),
                (facts.battery_empty_s, "after the battery ran out")]
        t, why = min(((t, w) for t, w in ends if t is not None), default=(math.inf, None), key=lambda e: e[0])
        return t, why

    def _pad_of(self, facts: RoundFacts, points: Array) -> tuple[PadSquare | None, int]:
        """The pad holding most contact points (ties: the nearest centre) and how many it holds."""
        if not len(points):
            return None, 0
        tol = self.rules.pad_height_tolerance_m
        mean = points[:, :2].mean(axis=0)
        best = max(facts.pads, key=lambda p: (int(p.holds(points, tol).sum()),
                                              -math.dist(mean, p.center_xy)), default=None)
        n = int(best.holds(points, tol).sum()) if best is not None else 0
        return (best, n) if n else (None, 0)

    def judge_geometry(self, facts: RoundFacts, obs: LandingObservation) -> tuple[PadSquare | None, str | None,
                                                                                   tuple[float, float] | None]:
        """(pad, reason it is invalid or None, offset of the mean contact point from the pad centre [m])."""
        points = np.asarray(obs.points_m, dtype=float).reshape(-1, 3)
        pad, inside = self._pad_of(facts, points)
        offset = None
        if pad is not None:
            mean = points[:, :2].mean(axis=0)
            offset = (float(mean[0] - pad.center_xy[0]), float(mean[1] - pad.center_xy[1]))
        if obs.other_contacts:
            return pad, f"not on its gear: {', '.join(sorted(set(obs.other_contacts)))} touching", offset
        if obs.legs_in_contact < obs.n_legs:
            return pad, f"resting on {obs.legs_in_contact} of {obs.n_legs} feet", offset
        if pad is None:
            return None, "no contact point on a pad", None
        if inside < len(points):
            return pad, f"{len(points) - inside} of {len(points)} contact points outside pad {pad.name}", offset
        return pad, None, offset

    def score_round(self, facts: RoundFacts, observations: Sequence[LandingObservation],
                    figures: RunFigures | None = None) -> ScoreSheet:
        """Judge every landing in time order and fill the score sheet."""
        fig = figures or RunFigures()
        end_s, end_why = self.end_of_round_s(facts)
        picture_ok = self.picture_counts(facts)
        by_name = {p.name: p for p in facts.pads}
        sequence = facts.sequence if self.rules.follow_sequence else None
        next_index = 0  # first sequence position still open
        scored: list[str] = []
        records: list[LandingRecord] = []
        attempted = 0
        for obs in sorted(observations, key=lambda o: o.t_s):
            if obs.armed or not obs.at_rest:
                continue  # not a landing (the vehicle must end disarmed and at rest)
            pad, reason, offset = self.judge_geometry(facts, obs)
            name = pad.name if pad is not None else None
            if obs.t_s >= end_s:
                records.append(LandingRecord(obs.t_s, name, False, end_why, offset, 0))
                continue
            attempted += 1
            if reason is None and not self.rules.landings_before_picture_count:
                if not picture_ok:
                    reason = "no readable reward picture within the deadline"
                elif obs.t_s < float(facts.picture_time_s or 0.0):
                    reason = "before the reward picture was sent"
            if reason is None and name in scored:
                records.append(LandingRecord(obs.t_s, name, True, None, offset, 0, repeat=True))
                continue
            if reason is None and sequence is not None:
                if name not in sequence:
                    reason = f"pad {name} is not in the landing sequence"
                elif sequence.index(name) < next_index:
                    reason = f"pad {name} is out of the sequence order"
                else:
                    next_index = sequence.index(name) + 1
            if reason is not None:
                records.append(LandingRecord(obs.t_s, name, False, reason, offset, 0))
                continue
            assert name is not None
            scored.append(name)
            records.append(LandingRecord(obs.t_s, name, True, None, offset, facts.reward(by_name[name])))
        return ScoreSheet(
            score=sum(r.points for r in records),
            max_achievable=sum(int(d) for d in facts.reward_true),
            landings_attempted=attempted,
            landings_valid=sum(r.valid for r in records),
            landings=tuple(records),
            crashed=facts.crash_time_s is not None,
            picture_readable=facts.picture_time_s is not None and facts.picture_readable,
            picture_time_s=facts.picture_time_s,
            reward_true=facts.reward_true,
            reward_read=facts.reward_read,
            sequence=facts.sequence if facts.sequence is not None else tuple(scored),
            battery_used=fig.battery_used,
            duration_s=fig.duration_s,
            loc_rmse_horizontal_m=fig.loc_rmse_horizontal_m,
            real_time_factor=fig.real_time_factor,
        )


# --- plumbing: watching a closed loop ---------------------------------------------------------------------------
@dataclass(frozen=True)
class ObserverParams:
    """How the observer samples the run (the battery is the loop's pack, ``sim.battery``)."""

    hold_s: float = unit("s", 0.5, "disarmed and at rest this long before a touchdown is recorded")


@dataclass
class _Episode:
    start_s: float
    recorded: bool = False


class Ldc2021Observer:
    """Watches a ``ClosedLoop`` for the referee (ground truth): landings, the first crash, battery use.

    At every ground-truth sample (``LoopParams.truth_rate_hz``) it reads the commander's arming state and the
    vehicle's speed and rate (at rest: below ``SimParams.rest_speed_m_s`` / ``rest_rate_rad_s``); once the
    vehicle has been disarmed and at rest for ``hold_s`` it records one ``LandingObservation`` from
    ``SimEngine.gear_contacts``; the episode ends when it arms or moves again. The starting rest on the take-off
    pad is not a landing. Attach it before ``loop.run()``; the mission reports the picture and the sequence
    (``picture_sent``, ``declare_sequence``); ``score_sheet(result)`` judges the round.

    Args:
        loop: the closed loop (its ``sim``, ``fcu`` and ``bus``).
        pads: the pads (``pads_from_arena(loop.sim.arena)``).
        reward_true: the intruder's string.
        rules: the rule parameters.
        params: sampling and battery parameters.
    """

    def __init__(self, loop: ClosedLoop, pads: Sequence[PadSquare], reward_true: str,
                 rules: Ldc2021Rules | None = None, params: ObserverParams | None = None) -> None:
        self.loop = loop
        self.pads = tuple(pads)
        self.reward_true = reward_true
        self.referee = Ldc2021Referee(rules)
        self.params = params or ObserverParams()
        self.observations: list[LandingObservation] = []
        self.crash: ContactEvent | None = None
        self.picture: tuple[float, bool, str | None] | None = None
        self.sequence: tuple[str, ...] | None = None
        self._episode: _Episode | None = _Episode(0.0, recorded=True)  # the start on the pad is no landing
        self._last_t_s: float | None = None
        loop.bus.subscribe(Topics.GROUND_TRUTH, self._on_truth)
        loop.bus.subscribe(Topics.CONTACTS, self._on_contact)

    # --- what the mission reports ---------------------------------------------------------------------------
    def picture_sent(self, t_s: float, readable: bool, reward_read: str | None = None) -> None:
        """The reward picture reached the ground station at ``t_s`` [s]; ``readable``: the judges can read it
        (e.g. ≥ 12 px per digit height, ARENAS.md). Only the first picture counts."""
        if self.picture is None:
            self.picture = (float(t_s), bool(readable), reward_read)

    def declare_sequence(self, pads: Sequence[str]) -> None:
        """The landing sequence the team chose (pad names, in order)."""
        self.sequence = tuple(pads)

    @property
    def battery_empty(self) -> bool:
        """The battery is empty: the flight is over (the mission should stop)."""
        return bool(self.loop.battery.empty)

    @staticmethod
    def _battery(result: RunResult | None) -> tuple[float, float | None]:
        """(capacity fraction used, empty time [s]) of the loop's pack (``RunResult.battery``)."""
        summary = None if result is None else result.battery
        if summary is None:
            return math.nan, None
        return float(summary.energy_used_fraction), summary.empty_time_s

    # --- sampling -------------------------------------------------------------------------------------------
    def _on_contact(self, event: ContactEvent) -> None:
        if event.crash and self.crash is None:
            self.crash = event

    def _on_truth(self, truth: Odometry) -> None:
        t_s = us_to_seconds(truth.t_us)
        self._last_t_s = t_s
        sim = self.loop.sim
        still = (float(np.linalg.norm(truth.linear_velocity_body)) < sim.params.rest_speed_m_s
                 and float(np.linalg.norm(truth.angular_velocity_body)) < sim.params.rest_rate_rad_s)
        if self.loop.fcu.status.armed or not still:
            self._episode = None
            return
        if self._episode is None:
            self._episode = _Episode(t_s)
        if not self._episode.recorded and t_s - self._episode.start_s >= self.params.hold_s:
            self._record(t_s)

    def _record(self, t_s: float) -> None:
        assert self._episode is not None
        sim = self.loop.sim
        g = sim.gear_contacts()
        self.observations.append(LandingObservation(
            t_s, g.points_m, g.touching, armed=bool(self.loop.fcu.status.armed), at_rest=True,
            legs_in_contact=len(g.legs_in_contact), n_legs=sim.vehicle.gear.n_legs,
            other_contacts=tuple(part for part, _ in g.other_parts)))
        self._episode.recorded = True

    # --- the verdict ----------------------------------------------------------------------------------------
    def facts(self, result: RunResult | None = None) -> RoundFacts:
        """The round facts so far (the crash from the contact events, else from ``result``)."""
        crash_t = us_to_seconds(self.crash.t_us) if self.crash is not None else None
        crash_with = self.crash.other if self.crash is not None else None
        if crash_t is None and result is not None and result.crashed:
            crash_t, crash_with = result.crash_time_s, result.crash_with
        t_pic, readable, read = self.picture if self.picture is not None else (None, False, None)
        return RoundFacts(self.pads, self.reward_true, t_pic, readable, read, self.sequence, crash_t, crash_with,
                          self._battery(result)[1])

    def score_sheet(self, result: RunResult, loc_rmse_horizontal_m: float = math.nan) -> ScoreSheet:
        """Judge the finished run (a touchdown still within its ``hold_s`` at the end is recorded now)."""
        if self._episode is not None and not self._episode.recorded and self._last_t_s is not None:
            self._record(self._last_t_s)
        figures = RunFigures(self._battery(result)[0], result.simulated_s, loc_rmse_horizontal_m,
                             result.real_time_factor)
        return self.referee.score_round(self.facts(result), self.observations, figures)

