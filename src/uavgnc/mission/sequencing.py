"""LDC 2021 landing-sequence selection (thesis §4.3.3, end; ARENAS.md "LDC 2021").

Once the reward string is read, the operator (here: the drone's CPU) picks "the landing sequence to follow in
order to maximize the reward considering the remaining endurance of the drone and the probability of success of
each landing". Three small models and one exact solver:

1. **Travel times** (``travel_times``): the time from being landed on pad ``i`` (or hovering at the start) to
   being landed and disarmed on pad ``j``. The horizontal path is the global planner's (§4.3.4: Dijkstra on the
   known 2-D map at the leg's cruise altitude, boxes lower than ``altitude − overfly_margin`` flown over, the
   rest and the nets inflated by the clearances, as ``mission.tour``), pruned of collinear points and
   shortcut. Each pruned segment is flown rest to rest with the trapezoid of eq. 4.31–4.36 (the thesis' local
   goals start and end in hover), and so are the climb and the descent; ``hover_at_corners=False`` instead
   times one trapezoid along the whole 3-D polyline, as ``mission.tour.WaypointTour`` flies it. A leg:

       re-arm + take-off (if leaving a pad) → climb to the cruise altitude h → path at h → descend to the
       approach height over pad j → align on the marker → descend at the landing speed → touchdown + disarm

   with ``h = max(cruise_altitude, approach altitudes of both ends, start altitude)``, capped below the ceiling;
   the approach altitude over a pad is its top + ``approach_height_m`` (capped too). One planner per distinct h
   and one search per unordered pair (a pad-to-pad path is flown backwards the other way): 11 points → 55
   searches. No return leg: the flight ends on the last pad (the battery runs out there, disarmed).

2. **Landing success** (``landing_probability``, ``pad_probabilities``). The touchdown position of the body
   centre relative to the pad centre is ``e ~ N(0, σ² I₂)``, with yaw aligned with the pad's sides. The feet
   sit at ``(±g_x, ±g_y)`` from the centre (half-spacing + foot radius), so all four are inside the
   ``s × s`` pad iff ``|e_x| ≤ m_x = s/2 − g_x`` and ``|e_y| ≤ m_y = s/2 − g_y`` (the extreme feet decide).
   The two components of an isotropic Gaussian are independent, and ``P(|e_x| ≤ m) = Φ(m/σ) − Φ(−m/σ) =
   2Φ(m/σ) − 1 = erf(m / (σ√2))``, hence

       p = [2Φ(m_x/σ) − 1] · [2Φ(m_y/σ) − 1] · ρ

   with ρ a reliability factor for failures not caused by the position error (ρ_box on box tops: sliding off
   the edge, the altimeter jump at the edge, the prop wash off the box; 1 on the floor). Independent error
   sources add in variance: ``σ² = σ_align² + σ_loc² (+ σ_box² on a box) (+ σ_wall² near a wall)``; σ_loc is
   the drift of the visual odometry during the blind end of the descent, when the marker has left the camera's
   field of view (§4.3.7: most lost points were inaccurate landings, for this reason); on a box top the marker
   is closer, it is lost earlier, and the descent ends over a 0.7–2 m drop; near a net or a box side the air is
   disturbed and the nets give the VO little texture. Defaults are assumptions, stated in ``LandingModelParams``.

3. **The sequence** (``best_sequence``, exact, Held–Karp dynamic programming over subsets): ``T[S][j]`` = least
   time to land on every pad of ``S`` ending on ``j``; ``T[{j}][j] = C[0, j]``, ``T[S ∪ {k}][k] = min_j T[S][j] +
   C[j, k]``. The answer maximises ``Σ_{i ∈ S} r_i p_i`` over the sets with ``min_j T[S][j] ≤ budget − reserve``
   (ties: less time); states over the budget are dropped early (times are positive). O(2ⁿ n²): 10 pads take
   ~25 ms. Pads with ``r_i p_i = 0`` are never worth visiting and are left out. The baseline
   ``greedy_order`` (``best_sequence(method="greedy-ratio" | "greedy-highest")``) takes the next pad by the best
   ``r p / time`` ratio, or the highest ``r p``, and can lose badly.

Pads are named by their ArUco id (the pad number of the reward string, ``rewards_from_string``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from uavgnc.core.known_map import KnownMap
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.guidance.grids import GridSpec, boxes_2d, inflate, with_border
from uavgnc.guidance.search import GridGraph, GridSearch, SearchParams, prune_collinear, shortcut
from uavgnc.guidance.trajectory import TrapezoidLimits, trapezoid_profile

START = "start"  # name of point 0 of a ``TravelTimes``


# ----------------------------------------------------------------------------------------------------------
# 1. travel times


@dataclass(frozen=True)
class TravelParams:
    """Flight and landing time model. Planning fields have the meaning and defaults of ``mission.tour.TourParams``.

    The landing times are assumptions for ROG-2 with PX4 (thesis §4.2.3 / §4.3.4 landing: align at the flight
    altitude with the vision PI, then descend while tracking; PX4 land detector + disarm).
    """

    cruise_altitude_m: float = unit("m", 1.5, "lowest leg altitude above the floor")
    approach_height_m: float = unit("m", 1.0, "hover height above a pad top while aligning on its marker")
    ceiling_margin_m: float = unit("m", 0.4, "no altitude closer than this to the top of the flight volume")
    clearance_m: float = unit("m", 0.45, "obstacle inflation: vehicle radius + margin")
    net_clearance_m: float = unit("m", 0.45, "distance kept from the nets")
    overfly_margin_m: float = unit("m", 0.4, "boxes lower than altitude − margin are flown over")
    resolution_m: float = unit("m", 0.1, "planning grid cell (thesis global map: 1 m; 0.1 m for timing)")
    keep_out_xy: tuple[tuple[float, float, float, float], ...] = unit(
        "m", (), "rectangles (x0, y0, x1, y1) never entered (e.g. the LDC black wall)")
    use_shortcuts: bool = unit("", True, "line-of-sight shortcuts after pruning (as mission.tour)")
    hover_at_corners: bool = unit("", True, "each segment rest to rest (§4.3.4); False: one trapezoid per leg")
    v_max_m_s: float = unit("m/s", 0.5, "horizontal cruise speed ṡ_M (eq. 4.29)")
    a_max_m_s2: float = unit("m/s^2", 0.4, "horizontal acceleration = deceleration s̈_M± (eq. 4.30)")
    v_z_m_s: float = unit("m/s", 0.5, "climb / descent speed between altitudes")
    a_z_m_s2: float = unit("m/s^2", 0.4, "vertical acceleration = deceleration")
    align_s: float = unit("s", 4.0, "hover over the pad while the vision PI aligns on the marker")
    land_speed_m_s: float = unit("m/s", 0.3, "final descent speed from the approach height to touchdown")
    touchdown_s: float = unit("s", 2.0, "ground contact → land detector → disarm")
    rearm_s: float = unit("s", 3.0, "arm, spin up and take-off checks before leaving a pad")

    def __post_init__(self) -> None:
        check_positive("TravelParams", cruise_altitude_m=self.cruise_altitude_m,
                       approach_height_m=self.approach_height_m, resolution_m=self.resolution_m,
                       v_max_m_s=self.v_max_m_s, a_max_m_s2=self.a_max_m_s2, v_z_m_s=self.v_z_m_s,
                       a_z_m_s2=self.a_z_m_s2, land_speed_m_s=self.land_speed_m_s)
        check_non_negative("TravelParams", ceiling_margin_m=self.ceiling_margin_m, clearance_m=self.clearance_m,
                           net_clearance_m=self.net_clearance_m, overfly_margin_m=self.overfly_margin_m,
                           align_s=self.align_s, touchdown_s=self.touchdown_s, rearm_s=self.rearm_s)


@dataclass(frozen=True, eq=False)
class Leg:
    """One leg, from landed on (or hovering at) ``origin`` to landed and disarmed on pad ``pad``.

    Attributes:
        origin, pad: point names (``START`` or a pad id).
        waypoints: ``(n, 3)`` [m] the flown polyline: origin top, climb, path at the cruise altitude, approach
            point over the pad (the final descent below it is the landing).
        length_m: horizontal path length [m].
        cruise_altitude_m: the leg's altitude h [m].
        takeoff_s, climb_s, cruise_s, descent_s, landing_s: the time parts [s] (with ``hover_at_corners`` off,
            the climb and the descent are inside ``cruise_s``).
    """

    origin: int | str
    pad: int
    waypoints: np.ndarray
    length_m: float
    cruise_altitude_m: float
    takeoff_s: float
    climb_s: float
    cruise_s: float
    descent_s: float
    landing_s: float

    @property
    def total_s(self) -> float:
        return self.takeoff_s + self.climb_s + self.cruise_s + self.descent_s + self.landing_s


@dataclass(frozen=True, eq=False)
class TravelTimes:
    """Leg times between the start (index 0) and the pads (indices 1..n).

    Attributes:
        names: ``(START, pad ids...)``.
        time_s: ``(n+1, n+1)`` [s], ``time_s[i, j]`` from point i to landed on pad j; ``inf`` where no path (and
            into the start, which is never a goal); 0 on the diagonal.
        legs: ``(i, j)`` → ``Leg`` for every finite entry off the diagonal.
        unreachable: ``(i, j)`` → reason, for the pairs without a path.
    """

    names: tuple[int | str, ...]
    time_s: np.ndarray
    legs: Mapping[tuple[int, int], Leg] = field(default_factory=dict)
    unreachable: Mapping[tuple[int, int], str] = field(default_factory=dict)

    @property
    def pads(self) -> tuple[int, ...]:
        return tuple(int(n) for n in self.names[1:])

    def index(self, pad: int) -> int:
        return self.names.index(pad)


class _Planner:
    """The global planner on ``known_map`` (one grid, one graph + search per altitude, Dijkstra, §4.3.4)."""

    def __init__(self, known_map: KnownMap, p: TravelParams) -> None:
        self.p, self.map = p, known_map
        self.grid = GridSpec.covering(known_map.lower_m[:2], known_map.upper_m[:2], p.resolution_m)
        self._by_altitude: dict[float, tuple[GridGraph, GridSearch]] = {}

    def search_at(self, altitude_m: float) -> tuple[GridGraph, GridSearch]:
        key = round(float(altitude_m), 6)
        if key not in self._by_altitude:
            p = self.p
            tall = [b for b in self.map.footprint_boxes() if b[4] > key - p.overfly_margin_m]
            occ = inflate(boxes_2d(self.grid, tall), p.clearance_m, p.resolution_m) | \
                inflate(with_border(np.zeros(self.grid.shape, bool)), p.net_clearance_m, p.resolution_m)
            xs, ys = self.grid.centers(0), self.grid.centers(1)
            for x0, y0, x1, y1 in p.keep_out_xy:
                occ[np.ix_((xs >= x0) & (xs <= x1), (ys >= y0) & (ys <= y1))] = True
            graph = GridGraph(occ)
            self._by_altitude[key] = (graph, GridSearch(graph, SearchParams(weight=0.0)))
        return self._by_altitude[key]

    def path(self, a_xy: np.ndarray, b_xy: np.ndarray, altitude_m: float, leave_band: bool) -> np.ndarray | str:
        """Pruned (and shortcut) waypoints ``(n, 2)`` [m] from a to b at ``altitude_m``, or why there is none;
        with ``leave_band`` an origin inside an inflated obstacle leaves it by the nearest free cell (a hovering
        start that drifted there), otherwise it is unreachable like a pad."""
        graph, search = self.search_at(altitude_m)
        cells = []
        for name, xy in (("origin", a_xy), ("pad", b_xy)):
            c = self.grid.cell_of(xy)
            if not self.grid.contains(c):
                return f"{name} ({xy[0]:.2f}, {xy[1]:.2f}) m is outside the map"
            if graph.occupancy[c]:
                if name == "pad" or not leave_band:
                    return f"{name} ({xy[0]:.2f}, {xy[1]:.2f}) m is inside an obstacle's clearance at {altitude_m} m"
                free = np.argwhere(~graph.occupancy)  # a start in the inflated band leaves it by the nearest cell
                if not len(free):
                    return "no free cell"
                c = tuple(int(v) for v in free[np.argmin(np.sum((free - np.asarray(c)) ** 2, axis=1))])
            cells.append(c)
        result = search.plan(cells[0], cells[1])
        if not result.found:
            return result.reason
        pts = prune_collinear(result.cells)
        if self.p.use_shortcuts:
            pts = shortcut(graph, pts)
        xy = self.grid.center_of(pts) if len(pts) >= 2 else np.zeros((2, 2))
        if len(pts) >= 2 and cells[0] != self.grid.cell_of(a_xy):  # keep the exit from the inflated band
            xy = np.vstack([xy[:1], xy])
        xy[0], xy[-1] = a_xy, b_xy
        return xy


def _rest_to_rest_s(length_m: float, limits: TrapezoidLimits) -> float:
    return trapezoid_profile(max(float(length_m), 0.0), limits).tf


def travel_times(known_map: KnownMap, pad_ids: Iterable[int] | None = None,
                 start_xyz: Sequence[float] | None = None, params: TravelParams | None = None,
                 start_landed: bool = False) -> TravelTimes:
    """Leg-time matrix [s] between the start and the pads of ``known_map`` (module docstring, model 1).

    Args:
        known_map: the briefing's map; pads are its markers (id → top centre [m]).
        pad_ids: the pads to consider (default: every marker of the map).
        start_xyz: where the sequence starts [m] (default: ``known_map.start_m`` at the cruise altitude);
            hovering there, or landed if ``start_landed`` (then the first leg re-arms and takes off).
        params: the time model.
    """
    p = params or TravelParams()
    pads = sorted(known_map.markers) if pad_ids is None else [int(i) for i in pad_ids]
    missing = [i for i in pads if i not in known_map.markers]
    if missing:
        raise ValueError(f"pads {missing} are not markers of the known map (ids {sorted(known_map.markers)})")
    if start_xyz is None:
        start_xyz = (*known_map.start_m[:2], p.cruise_altitude_m)
    start = np.asarray(start_xyz, float)
    if start.shape != (3,) or not np.all(np.isfinite(start)):
        raise ValueError(f"start_xyz must be a finite (x, y, z) [m], got {start_xyz!r}")
    top = np.array([start, *(np.asarray(known_map.markers[i], float) for i in pads)])
    ceiling = known_map.upper_m[2] - p.ceiling_margin_m
    approach = np.minimum(top[:, 2] + p.approach_height_m, ceiling)
    approach[0] = top[0, 2]
    if np.any(approach[1:] <= top[1:, 2]):
        bad = [pads[k] for k in np.nonzero(approach[1:] <= top[1:, 2])[0]]
        raise ValueError(f"pads {bad} are too close to the ceiling for an approach ({ceiling:.2f} m)")
    lateral = TrapezoidLimits(p.v_max_m_s, p.a_max_m_s2, p.a_max_m_s2)
    vertical = TrapezoidLimits(p.v_z_m_s, p.a_z_m_s2, p.a_z_m_s2)
    planner = _Planner(known_map, p)
    n = len(pads) + 1
    time = np.full((n, n), np.inf)
    np.fill_diagonal(time, 0.0)
    legs: dict[tuple[int, int], Leg] = {}
    unreachable: dict[tuple[int, int], str] = {}
    for i in range(n):
        for j in range(max(i + 1, 1), n):
            h = max(min(max(p.cruise_altitude_m, approach[i], approach[j]), ceiling), approach[0] if i == 0 else 0)
            xy = planner.path(top[i, :2], top[j, :2], h, leave_band=i == 0)
            for a, b in ((i, j), (j, i)) if i > 0 else ((i, j),):
                if isinstance(xy, str):
                    unreachable[(a, b)] = xy
                    continue
                path = xy if a == i else xy[::-1]
                floor_a = top[a, 2] if (a > 0 or start_landed) else approach[0]
                land = float(p.align_s + (approach[b] - top[b, 2]) / p.land_speed_m_s + p.touchdown_s)
                wp = np.vstack([[*top[a, :2], floor_a], np.column_stack([path, np.full(len(path), h)]),
                                [*top[b, :2], approach[b]]])
                seg = np.linalg.norm(np.diff(wp, axis=0), axis=1)
                climb, descent = h - floor_a, h - approach[b]
                horizontal = seg[1:-1]
                if p.hover_at_corners:
                    parts = (_rest_to_rest_s(climb, vertical), sum(_rest_to_rest_s(s, lateral) for s in horizontal),
                             _rest_to_rest_s(descent, vertical))
                else:
                    parts = (0.0, _rest_to_rest_s(float(seg.sum()), lateral), 0.0)
                takeoff = p.rearm_s if (a > 0 or start_landed) else 0.0
                leg = Leg(START if a == 0 else pads[a - 1], pads[b - 1], wp, float(horizontal.sum()), float(h),
                          takeoff, parts[0], parts[1], parts[2], land)
                legs[(a, b)] = leg
                time[a, b] = leg.total_s
    return TravelTimes((START, *pads), time, legs, unreachable)


# ----------------------------------------------------------------------------------------------------------
# 2. probability of a valid landing


@dataclass(frozen=True)
class LandingModelParams:
    """Pad-difficulty model (module docstring, model 2). σ values and ρ_box are assumptions chosen so that a
    floor pad succeeds ~97 % and a box pad ~72 % of the time (thesis §4.3.7: invalid landings cost most of the
    points not scored); the gear is ROG-2's (``sim.vehicles``: feet at ±0.10 × ±0.12 m, 7 mm radius)."""

    pad_size_m: float = unit("m", 1.0, "side of the square pad (ARENAS.md)")
    gear_half_x_m: float = unit("m", 0.107, "outer edge of the feet from the body centre, x")
    gear_half_y_m: float = unit("m", 0.127, "outer edge of the feet from the body centre, y")
    sigma_align_m: float = unit("m", 0.05, "residual of the vision PI alignment, per axis")
    sigma_loc_m: float = unit("m", 0.15, "VO drift during the blind end of the descent, per axis")
    sigma_box_m: float = unit("m", 0.15, "extra on a box top, per axis")
    sigma_wall_m: float = unit("m", 0.10, "extra near a net or a box side, per axis")
    near_wall_m: float = unit("m", 1.0, "a pad centre closer than this to a net or box side is near a wall")
    box_reliability: float = unit("", 0.85, "ρ_box: success factor of a box-top landing besides position")

    def __post_init__(self) -> None:
        check_positive("LandingModelParams", pad_size_m=self.pad_size_m, sigma_align_m=self.sigma_align_m,
                       box_reliability=self.box_reliability)
        check_non_negative("LandingModelParams", gear_half_x_m=self.gear_half_x_m, gear_half_y_m=self.gear_half_y_m,
                           sigma_loc_m=self.sigma_loc_m, sigma_box_m=self.sigma_box_m,
                           sigma_wall_m=self.sigma_wall_m, near_wall_m=self.near_wall_m)
        if self.box_reliability > 1:
            raise ValueError(f"LandingModelParams.box_reliability must be <= 1, got {self.box_reliability!r}")
        if max(self.gear_half_x_m, self.gear_half_y_m) >= self.pad_size_m / 2:
            raise ValueError("LandingModelParams: the landing gear does not fit on the pad")


def landing_probability(margin_x_m: float, margin_y_m: float, sigma_m: float, reliability: float = 1.0) -> float:
    """``p = [2Φ(m_x/σ) − 1] [2Φ(m_y/σ) − 1] ρ``: the probability that a touchdown error ``N(0, σ² I₂)`` [m] keeps
    the body centre within ``±m_x × ±m_y`` [m] (module docstring), times ``reliability``; 0 for a negative margin."""
    if not sigma_m > 0:
        raise ValueError(f"sigma_m must be > 0, got {sigma_m!r}")
    axis = [math.erf(m / (sigma_m * math.sqrt(2.0))) if m > 0 else 0.0 for m in (margin_x_m, margin_y_m)]
    return axis[0] * axis[1] * float(reliability)


def _distance_to_walls(known_map: KnownMap, x: float, y: float) -> float:
    """Distance [m] from (x, y) to the nearest net and to the nearest box side (boxes under (x, y) excluded)."""
    lo, hi = known_map.lower_m, known_map.upper_m
    d = min(x - lo[0], hi[0] - x, y - lo[1], hi[1] - y)
    for b in known_map.boxes:
        if b.contains_xy(x, y):
            continue
        dx = max(abs(x - b.center_xy[0]) - b.size_xy[0] / 2, 0.0)
        dy = max(abs(y - b.center_xy[1]) - b.size_xy[1] / 2, 0.0)
        d = min(d, math.hypot(dx, dy))
    return d


def pad_sigma_m(known_map: KnownMap, pad: int, params: LandingModelParams | None = None) -> float:
    """σ [m] of the touchdown error on ``pad``: ``sqrt(σ_align² + σ_loc² (+ σ_box²) (+ σ_wall²))``."""
    q = params or LandingModelParams()
    x, y, _ = known_map.markers[pad]
    var = q.sigma_align_m**2 + q.sigma_loc_m**2
    if known_map.ground_height(x, y) > 0:
        var += q.sigma_box_m**2
    if _distance_to_walls(known_map, x, y) < q.near_wall_m:
        var += q.sigma_wall_m**2
    return math.sqrt(var)


def pad_probabilities(known_map: KnownMap, pad_ids: Iterable[int] | None = None,
                      params: LandingModelParams | None = None) -> dict[int, float]:
    """Pad id → probability of a valid landing (model 2), for ``pad_ids`` (default: every marker)."""
    q = params or LandingModelParams()
    half = q.pad_size_m / 2
    out = {}
    for pad in sorted(known_map.markers) if pad_ids is None else [int(i) for i in pad_ids]:
        x, y, _ = known_map.markers[pad]
        rho = q.box_reliability if known_map.ground_height(x, y) > 0 else 1.0
        out[pad] = landing_probability(half - q.gear_half_x_m, half - q.gear_half_y_m,
                                       pad_sigma_m(known_map, pad, q), rho)
    return out


def rewards_from_string(reward_string: str) -> dict[int, int]:
    """The intruder's reward string (digit i = points of pad i, ARENAS.md) as pad id → points."""
    s = reward_string.strip()
    if not s.isdigit():
        raise ValueError(f"a reward string is made of digits, got {reward_string!r}")
    return {i + 1: int(c) for i, c in enumerate(s)}


# ----------------------------------------------------------------------------------------------------------
# 3. the sequence


@dataclass(frozen=True, eq=False)
class LandingSequence:
    """A chosen landing sequence.

    Attributes:
        order: pad ids in landing order.
        expected_score: ``Σ r_i p_i`` over the order [points].
        predicted_time_s: time from the start to the last disarm [s] (≤ ``usable_budget_s``).
        leg_times_s: the time of each leg [s]; leg k ends disarmed on ``order[k]``.
        usable_budget_s: ``budget − reserve`` [s].
        method: "held-karp", "greedy-ratio" or "greedy-highest".
        legs: the ``Leg`` objects (waypoints to fly) when built from a ``TravelTimes``.
    """

    order: tuple[int, ...]
    expected_score: float
    predicted_time_s: float
    leg_times_s: tuple[float, ...]
    usable_budget_s: float
    method: str
    legs: tuple[Leg, ...] = ()


_TIE = 1e-9


def held_karp(values: Sequence[float] | np.ndarray, time_s: np.ndarray,
              budget_s: float) -> tuple[tuple[int, ...], float, float]:
    """Exact best order over indices ``1..n`` (model 3): maximise ``Σ values`` of the visited set with the time
    ``Σ time_s[prev, next]`` from index 0 ≤ ``budget_s`` [s]; ties: less time. Returns ``(order, value, time)``;
    entries with a value ≤ 0 or no finite way in are never visited."""
    v = np.asarray(values, float)
    c = np.asarray(time_s, float)
    if c.shape != (len(v) + 1, len(v) + 1):
        raise ValueError(f"time_s must be ({len(v) + 1}, {len(v) + 1}) for {len(v)} values, got {c.shape}")
    if np.any(c[~np.eye(len(c), dtype=bool)] <= 0):
        raise ValueError("leg times must be > 0 off the diagonal (inf where there is no way)")
    keep = np.nonzero(v > 0)[0]
    n = len(keep)
    if n > 20:
        raise ValueError(f"held_karp over {n} pads needs 2^{n} states: too many")
    if n == 0:
        return (), 0.0, 0.0
    vals = v[keep]
    cost = c[np.ix_(np.r_[0, keep + 1], np.r_[0, keep + 1])]
    inner = cost[1:, 1:].copy()
    np.fill_diagonal(inner, np.inf)
    full = 1 << n
    bits = 1 << np.arange(n)
    best = np.full((full, n), np.inf)
    parent = np.full((full, n), -1, np.int64)
    first = cost[0, 1:]
    ok = first <= budget_s
    best[bits[ok], np.nonzero(ok)[0]] = first[ok]
    for mask in range(1, full):
        row = best[mask]
        if not np.isfinite(row).any():
            continue
        cand = row[:, None] + inner  # cand[j, k]: via last j to k
        arg = np.argmin(cand, axis=0)
        t = cand[arg, np.arange(n)]
        new = np.nonzero(((mask & bits) == 0) & (t <= budget_s))[0]
        if len(new):
            dest = mask | bits[new]
            better = t[new] < best[dest, new]
            best[dest[better], new[better]] = t[new][better]
            parent[dest[better], new[better]] = arg[new][better]
    members = (np.arange(full)[:, None] & bits) != 0
    value = members @ vals
    tmin = best.min(axis=1)
    tmin[0] = 0.0
    feasible = np.isfinite(tmin)
    top = value[feasible].max()
    ties = np.nonzero(feasible & (value >= top - _TIE * (1 + abs(top))))[0]
    mask = int(ties[np.argmin(tmin[ties])])
    order: list[int] = []
    if mask:
        last = int(np.argmin(best[mask]))
        while last >= 0:
            order.append(last)
            mask, last = mask & ~(1 << last), int(parent[mask, last])
    order.reverse()
    idx = tuple(int(keep[k]) + 1 for k in order)
    return idx, float(sum(v[i - 1] for i in idx)), float(tmin[ties].min())


def greedy_order(values: Sequence[float] | np.ndarray, time_s: np.ndarray, budget_s: float,
                 rule: str = "ratio") -> tuple[tuple[int, ...], float, float]:
    """Greedy baseline over indices ``1..n`` (as ``held_karp``): from the current point, the feasible unvisited
    index with the best ``value / leg time`` (``rule="ratio"``) or the highest value (``"highest"``, ties: the
    nearest), until none fits in ``budget_s`` [s]."""
    if rule not in ("ratio", "highest"):
        raise ValueError(f"greedy rule must be 'ratio' or 'highest', got {rule!r}")
    v = np.asarray(values, float)
    c = np.asarray(time_s, float)
    here, elapsed, order = 0, 0.0, []
    left = {i + 1 for i in range(len(v)) if v[i] > 0}
    while True:
        fit = [j for j in left if elapsed + c[here, j] <= budget_s]
        if not fit:
            break
        score = {j: (v[j - 1] / c[here, j] if rule == "ratio" else v[j - 1], -c[here, j]) for j in sorted(fit)}
        j = max(score, key=score.__getitem__)
        elapsed += c[here, j]
        order.append(j)
        left.remove(j)
        here = j
    return tuple(order), float(sum(v[i - 1] for i in order)), elapsed


def best_sequence(travel: TravelTimes, rewards: Mapping[int, float], probabilities: Mapping[int, float],
                  budget_s: float, reserve_s: float = 60.0, method: str = "held-karp") -> LandingSequence:
    """The landing sequence maximising the expected score within the remaining battery.

    Args:
        travel: leg times (``travel_times``).
        rewards: pad id → points (``rewards_from_string``); pads missing count 0.
        probabilities: pad id → probability of a valid landing (``pad_probabilities``); missing count 0.
        budget_s: remaining endurance from the start of the sequence [s] (e.g. 1200 s − time flown).
        reserve_s: kept unused [s] for the errors of the time model (hovers, re-planning, slower landings).
        method: "held-karp" (exact), "greedy-ratio" or "greedy-highest" (baselines).
    """
    check_non_negative("best_sequence", budget_s=budget_s, reserve_s=reserve_s)
    values = np.array([float(rewards.get(p, 0.0)) * float(probabilities.get(p, 0.0)) for p in travel.pads])
    if any(not 0 <= float(probabilities.get(q, 0.0)) <= 1 for q in travel.pads) or np.any(values < 0) \
            or not np.all(np.isfinite(values)):
        raise ValueError("rewards must be finite and >= 0, probabilities in [0, 1]")
    usable = budget_s - reserve_s
    if method == "held-karp":
        idx, value, t = held_karp(values, travel.time_s, usable)
    elif method in ("greedy-ratio", "greedy-highest"):
        idx, value, t = greedy_order(values, travel.time_s, usable, method.split("-")[1])
    else:
        raise ValueError(f"method must be 'held-karp', 'greedy-ratio' or 'greedy-highest', got {method!r}")
    hops = list(zip((0, *idx), idx, strict=False))
    return LandingSequence(tuple(travel.pads[i - 1] for i in idx), value, t,
                           tuple(float(travel.time_s[a, b]) for a, b in hops), usable, method,
                           tuple(travel.legs[h] for h in hops if h in travel.legs))
