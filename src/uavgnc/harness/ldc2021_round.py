"""An LDC 2021 round (ARENAS.md "LDC 2021", thesis §4.3): what the organisers draw before it and the world it
makes.

A round draws, from its seed (``core.rng.component_rng(seed, "round")``): the take-off pad (any pad, those on
boxes included), three distinct robot ids from 21–26 of which two are announced as collaborative (the third
is the intruder), the 10-digit reward string (digit i = points of a valid landing on the pad carrying ArUco
i) and each robot's region: the arena file's region moved by up to ``region_shift_m`` and resized by a factor
in ``region_scale`` per axis, kept on free floor (``obstacle_margin_m`` from every box and the PTZ pole,
``pad_margin_m`` from the floor pads, ``net_margin_m`` from the nets, apart from the other regions). The
drone is told the take-off pad and the collaborative ids (``Ldc2021Round.briefing``), never the regions, the
intruder id or the rewards. Any of the drawn facts can be given instead (a user's round); each is checked
and a bad one raises ``RoundError`` naming the field.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from uavgnc.core.params import unit
from uavgnc.core.rng import component_rng
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.markers import parse_marker

Vec2 = tuple[float, float]
Region = tuple[Vec2, Vec2]
ROBOT_IDS = tuple(range(21, 27))
"""The ArUco ids the LDC 2021 ground robots carry (ARENAS.md)."""


class RoundError(ValueError):
    """A round fact that cannot be: ``field`` names it (``round.reward``, ...), ``value`` is what was given."""

    def __init__(self, field: str, problem: str, value: object) -> None:
        super().__init__(f"{field}: {problem} (got {value!r})")
        self.field, self.problem, self.value = field, problem, value


@dataclass(frozen=True)
class RoundRules:
    """How the organisers draw a round (our choices where ARENAS.md says only "moved and resized")."""

    region_shift_m: float = unit("m", 1.0, "largest move of a region's centre along x and along y")
    region_scale: tuple[float, float] = (0.75, 1.25)
    obstacle_margin_m: float = unit("m", 0.3, "free floor between a region and any box or pole")
    pad_margin_m: float = unit("m", 0.1, "free floor between a region and a floor pad")
    net_margin_m: float = unit("m", 0.5, "free floor between a region and the nets")
    region_gap_m: float = unit("m", 0.5, "between two robots' regions")
    draws: int = 400


@dataclass(frozen=True)
class Ldc2021Round:
    """The facts of one round.

    Attributes:
        seed: the round's seed.
        takeoff_pad: name of the pad the drone takes off from (announced).
        robot_ids: ArUco id of each robot of the arena file, in file order.
        collaborative_ids: the two ids announced as collaborative.
        reward: the intruder's string, one digit per pad (digit i: pad with ArUco i).
        regions: each robot's confining region ((x_min, y_min), (x_max, y_max)) [m], never told.
    """

    seed: int
    takeoff_pad: str
    robot_ids: tuple[int, ...]
    collaborative_ids: tuple[int, int]
    reward: str
    regions: tuple[Region, ...]

    @property
    def intruder_id(self) -> int:
        return next(i for i in self.robot_ids if i not in self.collaborative_ids)

    @property
    def briefing(self) -> dict[str, object]:
        """What the team is told before the round (beyond the arena file's known map)."""
        return {"takeoff_pad": self.takeoff_pad, "collaborative_ids": list(self.collaborative_ids)}

    def to_dict(self) -> dict[str, object]:
        return {"seed": self.seed, "takeoff_pad": self.takeoff_pad, "robot_ids": list(self.robot_ids),
                "collaborative_ids": list(self.collaborative_ids), "intruder_id": self.intruder_id,
                "reward": self.reward, "regions": [[list(lo), list(hi)] for lo, hi in self.regions]}


def numbered_pads(arena: ArenaSpec) -> dict[int, str]:
    """ArUco id → pad name of the arena's ArUco pads (the reward's digit i belongs to the pad with ArUco i)."""
    out: dict[int, str] = {}
    for pad in arena.pads:
        if pad.marker:
            kind, payload = parse_marker(pad.marker)
            if kind == "aruco":
                out[int(payload)] = pad.name
    return out


def pad_rewards(arena: ArenaSpec, reward: str) -> dict[str, int]:
    """Pad name → points of a valid landing on it (digit i of ``reward`` for the pad with ArUco i)."""
    pads = numbered_pads(arena)
    return {pads[i + 1]: int(d) for i, d in enumerate(reward) if i + 1 in pads}


def _check_reward(arena: ArenaSpec, reward: object) -> str:
    pads = numbered_pads(arena)
    n = len(pads)
    if not isinstance(reward, str) or not reward.isascii() or not reward.isdigit():
        raise RoundError("round.reward", "must be a string of digits 0-9", reward)
    if len(reward) != n or sorted(pads) != list(range(1, n + 1)):
        raise RoundError("round.reward", f"must have one digit per pad: {n} pads with ArUco ids "
                         f"{sorted(pads)} (they must be 1..{n})", reward)
    return reward


def _check_collaborative(ids: object, robot_ids: Sequence[int]) -> tuple[int, int]:
    if not isinstance(ids, (list, tuple)) or len(ids) != 2 or \
            not all(isinstance(i, int) and not isinstance(i, bool) for i in ids):
        raise RoundError("round.collaborative_ids", "must be two integer robot ids", ids)
    if ids[0] == ids[1]:
        raise RoundError("round.collaborative_ids", "must be two different ids", ids)
    for i in ids:
        if i not in ROBOT_IDS:
            raise RoundError("round.collaborative_ids", f"ids must lie in {ROBOT_IDS[0]}-{ROBOT_IDS[-1]}", ids)
        if i not in robot_ids:
            raise RoundError("round.collaborative_ids", f"id {i} is not one of the round's robots {list(robot_ids)}",
                             ids)
    return (int(ids[0]), int(ids[1]))


def _blocked_rects(arena: ArenaSpec, rules: RoundRules) -> list[tuple[float, float, float, float]]:
    """Rectangles (x0, y0, x1, y1) a region must not touch: boxes, the PTZ pole and floor pads, with margins."""
    out = []
    m = rules.obstacle_margin_m
    for b in arena.boxes:
        (cx, cy), (w, d) = b.center_xy, b.footprint
        out.append((cx - w / 2 - m, cy - d / 2 - m, cx + w / 2 + m, cy + d / 2 + m))
    if arena.ptz is not None:
        x, y, _ = arena.ptz.position_m
        r = arena.ptz.mount_radius_m + m
        out.append((x - r, y - r, x + r, y + r))
    for p in arena.pads:
        if p.z == 0.0:
            h = p.size / 2 + rules.pad_margin_m
            out.append((p.center_xy[0] - h, p.center_xy[1] - h, p.center_xy[0] + h, p.center_xy[1] + h))
    return out


def _overlaps(a: tuple[float, float, float, float], b: tuple[float, float, float, float]) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def region_is_free(arena: ArenaSpec, region: Region, others: Sequence[Region] = (),
                   rules: RoundRules | None = None) -> bool:
    """Whether ``region`` lies on free floor by the rules' margins (and apart from ``others``)."""
    r = rules or RoundRules()
    (x0, y0), (x1, y1) = region
    hx, hy = arena.size_m[0] / 2 - r.net_margin_m, arena.size_m[1] / 2 - r.net_margin_m
    if x0 < -hx or y0 < -hy or x1 > hx or y1 > hy:
        return False
    rect = (x0, y0, x1, y1)
    if any(_overlaps(rect, b) for b in _blocked_rects(arena, r)):
        return False
    g = r.region_gap_m
    return not any(_overlaps(rect, (a[0] - g, a[1] - g, b[0] + g, b[1] + g)) for a, b in others)


def _draw_regions(arena: ArenaSpec, rng: np.random.Generator, rules: RoundRules) -> tuple[Region, ...]:
    out: list[Region] = []
    for robot in arena.robots:
        lo, hi = np.array(robot.region_min_xy, float), np.array(robot.region_max_xy, float)
        centre, half = (lo + hi) / 2, (hi - lo) / 2
        least = robot.radius_m + 0.05  # the region must hold the robot
        chosen: Region | None = None
        for _ in range(rules.draws):
            c = centre + rng.uniform(-rules.region_shift_m, rules.region_shift_m, 2)
            h = np.maximum(half * rng.uniform(*rules.region_scale, 2), least)
            cand = ((float(c[0] - h[0]), float(c[1] - h[1])), (float(c[0] + h[0]), float(c[1] + h[1])))
            if region_is_free(arena, cand, out, rules):
                chosen = cand
                break
        if chosen is None:  # the file's own region, if it is free
            chosen = ((float(lo[0]), float(lo[1])), (float(hi[0]), float(hi[1])))
            if not region_is_free(arena, chosen, out, rules):
                raise RoundError(f"robots[{robot.name}].region", "no free floor to move or keep this region on "
                                 f"after {rules.draws} draws", [list(chosen[0]), list(chosen[1])])
        out.append(chosen)
    return tuple(out)


def draw_round(arena: ArenaSpec, seed: int, *, takeoff_pad: str | None = None, reward: str | None = None,
               collaborative_ids: Sequence[int] | None = None, rules: RoundRules | None = None) -> Ldc2021Round:
    """The round of ``seed`` on ``arena`` (see the module docstring); given facts replace the drawn ones."""
    r = rules or RoundRules()
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise RoundError("round.seed", "must be a non-negative integer", seed)
    if len(arena.robots) != 3:
        raise RoundError("arena.robots", "an LDC 2021 round needs exactly three ground robots",
                         [rb.name for rb in arena.robots])
    pads = numbered_pads(arena)
    if not pads:
        raise RoundError("arena.pads", "an LDC 2021 round needs ArUco pads", [p.name for p in arena.pads])
    rng = component_rng(seed, "round")
    names = [p.name for p in arena.pads]
    drawn_pad = names[int(rng.integers(len(names)))]
    ids = tuple(int(i) for i in rng.choice(ROBOT_IDS, size=3, replace=False))
    collab = tuple(int(i) for i in rng.choice(ids, size=2, replace=False))
    drawn_reward = "".join(str(int(d)) for d in rng.integers(0, 10, size=len(pads)))
    regions = _draw_regions(arena, rng, r)
    if takeoff_pad is not None and takeoff_pad not in names:
        raise RoundError("round.takeoff_pad", f"no such pad; pads: {', '.join(names)}", takeoff_pad)
    return Ldc2021Round(
        seed=seed, takeoff_pad=takeoff_pad if takeoff_pad is not None else drawn_pad, robot_ids=ids,
        collaborative_ids=_check_collaborative(list(collaborative_ids), ids) if collaborative_ids is not None
        else (collab[0], collab[1]),
        reward=_check_reward(arena, reward if reward is not None else drawn_reward), regions=regions)


def round_arena(arena: ArenaSpec, rnd: Ldc2021Round) -> ArenaSpec:
    """The world of a round: the robots with their ids, regions and the intruder's label, the take-off point on
    the announced pad (on its box top for a pad on a box)."""
    robots = tuple(dataclasses.replace(rb, marker=f"aruco:{i}", region_min_xy=lo, region_max_xy=hi,
                                       label=rnd.reward if i == rnd.intruder_id else "")
                   for rb, i, (lo, hi) in zip(arena.robots, rnd.robot_ids, rnd.regions, strict=True))
    pad = arena.pad(rnd.takeoff_pad)
    x, y = (float(v) for v in pad.center_xy)
    return dataclasses.replace(arena, robots=robots, start_position=(x, y, float(pad.z)))

