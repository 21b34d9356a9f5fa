"""Probabilistic exploration for the LDC 2021 intruder search (thesis §4.3.3, Algorithm 2, eq. 4.26–4.28).

``P_map`` is a probability distribution over the cells of a ``res`` = 1 m grid covering the known field
(``guidance.grids.GridSpec`` indexing ``[ix, iy]`` along the ``map`` ENU axes). Each time camera frames have
been processed, ``ProbabilisticSearch.update`` runs Algorithm 2 on them: a frame showing the intruder's ArUco
ends the search with its ``map`` position (Camera2Map, eq. 4.26); a frame showing a collaborative robot
discounts the area around it (DiscountArea); a frame showing no robot discounts what the camera could have
seen (DiscountCameraFovs); then BestWaypoint (eq. 4.27) gives the next ``(x, y)`` to fly at the mission's
altitude. Choices the thesis leaves open, made here:

* **Free cells** (Assumption 2.1). A cell is blocked when a known box footprint, grown by ``clearance_m``,
  overlaps the cell's open square with positive area (a partly covered cell is blocked; a box edge lying on a
  cell border does not block the neighbour); boxes of any height block (robots are never on obstacles). With
  ``clearance_m`` = 0 a robot at a free cell's centre is at least ``res/2`` = 0.5 m from every box.
* **Initial probability** (Assumption 2.2, "number of free, contiguous cells"; ``prior="open_space"``): each
  free cell weighs the number of free cells in its ``k × k`` neighbourhood (cells beyond the field count as
  not free), normalised; ``prior="uniform"`` (no idea where the robots are: the regions are never told)
  weighs every free cell 1. Blocked cells stay at 0 for ever.
* **Discount** ("decreased to a user defined value", the others increase): observed free cells are set to
  ``min(p, v)`` with ``v = discount_fraction / N_free`` (a fraction of the uniform value), the unobserved
  cells are scaled by one factor so that the map sums to 1 (if nothing is left unobserved, the whole map is
  normalised).
* **DiscountCameraFovs.** Down camera: the cell under the drone (under its optical centre, a few cm away), if a
  robot marker at the nadir would show ``min_marker_side_px`` (from the altitude and the focal length). Forward
  camera and PTZ: the optical-axis azimuth in ``map`` is rounded to the nearest 45°; the cells of the
  8-connected grid line from the camera's cell in that direction (**one cell wide**, "in the computed
  direction") whose centre lies at a horizontal distance in ``[d⁻, d_max]`` from the camera are discounted, with
  ``d⁻`` of eq. 4.28 (the height is the camera's above the marker plane ``target_height_m``), ``d_max = min(d⁺,
  d_top)``: ``d⁺`` where the marker's shortest projected side ``f s h / (d² + h²)`` (on-axis, foreshortened
  along the line of sight; ``f`` the vertical focal length, times the zoom) falls to ``min_marker_side_px``,
  ``d_top`` where the top image edge meets the marker plane (∞ with the horizon in view). A cell is skipped when
  a known box hides it: the straight sight line from the optical centre to the cell centre at
  ``target_height_m`` crosses a box (exact segment/box test; the first ``self_clearance_m`` of the line,
  horizontally, are not tested, so the PTZ's own pole does not hide everything).
* **DiscountArea**: the free cells whose centre is within ``collaborative_radius_m`` of the robot.
* **BestWaypoint** (4.27): the argmax cell centre; cells within ``tie_tolerance`` (relative) of the maximum
  tie and the one nearest the drone wins (then the lowest ``(ix, iy)``).
* **Re-entry** after the intruder is lost (``reenter``): ``P ∝ exp(−d²/2σ²)`` over the free cells, ``d`` the
  distance of a cell centre from the last sighting, ``σ = max(reentry_min_sigma_m, v_robot · Δt_lost)``.
* An intruder is a marker id in ``robot_ids`` (21–26) not among the announced collaborative ids; other ids
  (the pads) do not count as robots. When any frame of an update shows the intruder, ``P_map`` is not touched
  (Algorithm 2 returns); the sighting nearest the camera is reported. A robot detection without a pose can
  be located by no one: its frame discounts nothing.

Use from a mission: build one ``ProbabilisticSearch`` from the briefing's ``KnownMap``, the cameras (optical
``frame_id`` → ``SearchCamera``) and the announced ids; each time images have been processed call
``update(t_us, T_MB, frames)`` and fly ``waypoint_xy`` at the search altitude until ``intruder_found``; when
tracking loses the intruder call ``reenter`` (or ``note_sighting`` while tracking) and go on calling ``update``.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.ndimage import correlate

from uavgnc.core.camera_geometry import mount_rotation
from uavgnc.core.detections import MarkerDetection
from uavgnc.core.known_map import KnownMap
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.rotations import quat_to_rotmat, rotmat_to_quat
from uavgnc.core.transforms import Transform
from uavgnc.guidance.grids import GridSpec

Array = NDArray[np.float64]
_OCTANT_STEPS = ((1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1))


# ---------------------------------------------------------------- pure functions (the thesis' equations)

def camera_to_map(t_CT: ArrayLike, T_MB: Transform, T_BC: Transform) -> Array:
    """Camera2Map, eq. 4.26: ``t_MT = p_MB + R_MB R_CB^T (t_CT − t_CB)`` [m].

    ``T_MB`` is the map-frame body pose (thesis: ``p_MB = p_OB + b_MO``, ``R_MB = R_OB``); ``T_BC`` the camera
    pose in ``base_link`` (``T_CB = T_BC⁻¹``, so ``t_CB`` is the body origin in the optical frame). For a
    camera fixed in the field (the PTZ) pass ``T_MB = Transform.identity()`` and ``T_BC = T_MC``.
    """
    T_CB = T_BC.inverse()
    R_MB, R_CB = quat_to_rotmat(T_MB.rotation), quat_to_rotmat(T_CB.rotation)
    return T_MB.translation + R_MB @ R_CB.T @ (np.asarray(t_CT, float).reshape(3) - T_CB.translation)


def near_distance(height_m: float, pitch_down_rad: float, vfov_rad: float) -> float:
    """``d⁻ = h / tan(θ_cam + fov_v/2)`` (eq. 4.28) [m]: where the bottom image edge meets the floor; 0 when
    that edge is at or past the nadir, ∞ when it looks above the horizon."""
    a = pitch_down_rad + vfov_rad / 2
    if a >= math.pi / 2:
        return 0.0
    return math.inf if a <= 0.0 else height_m / math.tan(a)


def top_edge_distance(height_m: float, pitch_down_rad: float, vfov_rad: float) -> float:
    """Where the top image edge meets the floor [m] (∞ when the horizon is in view)."""
    a = pitch_down_rad - vfov_rad / 2
    return math.inf if a <= 0.0 else height_m / math.tan(min(a, math.pi / 2))


def far_distance(height_m: float, focal_px: float, marker_side_m: float, min_side_px: float) -> float:
    """``d⁺`` [m]: horizontal distance at which a floor marker of side ``s`` seen from height ``h`` shows its
    shortest projected side ``f s h / (d² + h²)`` = ``min_side_px``, i.e. ``√(f s h / n − h²)``; NaN when even
    at the nadir (``f s / h``) it is smaller (then nothing is detectable; NaN compares False)."""
    q = focal_px * marker_side_m * height_m / min_side_px - height_m**2
    return math.sqrt(q) if height_m > 0 and q >= 0 else math.nan


def round_heading_45(yaw_rad: float) -> int:
    """Octant ``k`` (0 = east, counter-clockwise) of the heading rounded to the nearest 45°: ``k·π/4``."""
    return round(yaw_rad / (math.pi / 4)) % 8


def free_cells(known_map: KnownMap, grid: GridSpec, clearance_m: float = 0.0) -> NDArray[np.bool_]:
    """``[ix, iy]`` True where no known box footprint grown by ``clearance_m`` overlaps the cell (module
    docstring: positive-area overlap blocks)."""
    res = grid.resolution_m
    x0, y0 = (grid.origin_m[a] + np.arange(grid.shape[a]) * res for a in (0, 1))
    x1, y1 = x0 + res, y0 + res
    free = np.ones(grid.shape, bool)
    eps = 1e-9
    for bx0, by0, _, bx1, by1, _ in known_map.corner_boxes():
        in_x = (bx0 - clearance_m < x1 - eps) & (bx1 + clearance_m > x0 + eps)
        in_y = (by0 - clearance_m < y1 - eps) & (by1 + clearance_m > y0 + eps)
        free[np.ix_(in_x, in_y)] = False
    return free


def open_space_prior(free: NDArray[np.bool_], neighbourhood_cells: int = 3) -> Array:
    """Assumption 2.2: each free cell weighs the free cells of its ``k × k`` neighbourhood (beyond the grid:
    not free); normalised to sum 1 (all zero without free cells)."""
    k = int(neighbourhood_cells)
    w = correlate(free.astype(float), np.ones((k, k)), mode="constant", cval=0.0) * free
    s = w.sum()
    return w / s if s > 0 else w


def discount(P: Array, observed: NDArray[np.bool_], value: float) -> Array:
    """Observed cells decreased to ``min(p, value)``, the others scaled to keep ``ΣP = 1`` (module docstring)."""
    seen = P[observed]
    new = np.minimum(seen, value)
    kept, total = float(new.sum()), float(P.sum())
    left = total - float(seen.sum())
    if left > 1e-12 * total and kept < 1.0:
        out = P * ((1.0 - kept) / left)
        out[observed] = new
        return out
    out = P.copy()
    out[observed] = new
    return out / out.sum() if out.sum() > 0 else out


def sight_lines_clear(origin_m: ArrayLike, targets_m: ArrayLike, corner_boxes: Sequence[Sequence[float]],
                      self_clearance_m: float = 0.1) -> NDArray[np.bool_]:
    """For each target ``(n, 3)`` [m]: True when the segment from ``origin_m`` crosses no box ``(x0, y0, z0,
    x1, y1, z1)`` with positive length (slab test), its first ``self_clearance_m`` (horizontal) excepted."""
    T = np.asarray(targets_m, float).reshape(-1, 3)
    B = np.asarray(corner_boxes, float).reshape(-1, 6)
    if len(B) == 0 or len(T) == 0:
        return np.ones(len(T), bool)
    o = np.asarray(origin_m, float).reshape(3)
    D = T - o
    D[np.abs(D) < 1e-12] = 1e-12  # no motion along an axis: its slab gives ±1e12·gap, i.e. always or never
    inv = 1.0 / D[:, None, :]
    ta, tb = (B[:, :3] - o) * inv, (B[:, 3:] - o) * inv  # (n, boxes, 3)
    t_lo = np.minimum(ta, tb).max(axis=2)
    t_hi = np.maximum(ta, tb).min(axis=2)
    t0 = np.minimum(1.0, self_clearance_m / np.hypot(D[:, 0], D[:, 1]))[:, None]
    return ~(np.maximum(t_lo, t0) < np.minimum(t_hi, 1.0) - 1e-12).any(axis=1)


def ptz_pose(position_m: ArrayLike, pan_rad: float, tilt_rad: float) -> Transform:
    """``T_MC`` of the fixed PTZ (pan: ENU azimuth of the optical axis, tilt: below the horizontal) [m, rad]."""
    return Transform(np.asarray(position_m, float), rotmat_to_quat(mount_rotation(pan_rad, tilt_rad)))


# ---------------------------------------------------------------- parameters and messages

class CameraRole(enum.Enum):
    """How DiscountCameraFovs treats a camera: the cell below, or a 45° strip from d⁻ to d⁺."""

    DOWN = "down"
    OBLIQUE = "oblique"  # the forward-looking onboard camera and the fixed PTZ


@dataclass(frozen=True)
class SearchCamera:
    """A camera feeding the search.

    Attributes:
        role: ``CameraRole.DOWN`` or ``CameraRole.OBLIQUE``.
        T_BC: camera (optical frame) pose in ``base_link``; with ``fixed_in_map`` the default ``T_MC``.
        vfov_rad: full vertical field of view at zoom 1 [rad].
        height_px: image rows [px]; the vertical focal length is ``(H/2)/tan(fov_v/2)`` [px] (eq. B.9).
        fixed_in_map: True for the PTZ (the body pose is ignored; a frame may give its current ``T_BC``).
    """

    role: CameraRole
    T_BC: Transform
    vfov_rad: float
    height_px: int
    fixed_in_map: bool = False

    def __post_init__(self) -> None:
        check_positive("SearchCamera", vfov_rad=self.vfov_rad, height_px=self.height_px)
        if self.vfov_rad >= math.pi:
            raise ValueError(f"SearchCamera.vfov_rad must be < pi, got {self.vfov_rad!r}")

    def focal_px(self, zoom: float = 1.0) -> float:
        """Vertical focal length at ``zoom`` [px]."""
        return zoom * self.height_px / 2 / math.tan(self.vfov_rad / 2)

    def vfov_at(self, zoom: float = 1.0) -> float:
        """Vertical field of view at ``zoom`` [rad]."""
        return 2 * math.atan(math.tan(self.vfov_rad / 2) / zoom)


@dataclass(frozen=True)
class CameraFrame:
    """One processed image: its camera ``frame_id`` (a key of the search's cameras), the marker detections
    found in it (empty: no marker), and optionally the body pose at capture ``T_MB`` (default: the update's),
    the camera's current ``T_BC`` (PTZ pan/tilt: ``ptz_pose``) and ``zoom``."""

    frame_id: str
    detections: tuple[MarkerDetection, ...] = ()
    T_MB: Transform | None = None
    T_BC: Transform | None = None
    zoom: float = 1.0


@dataclass(frozen=True)
class ProbabilisticSearchParams:
    """Parameters of Algorithm 2 (the thesis gives the 1 m grid, §4.3.3; the other values are this project's,
    see the module docstring)."""

    resolution_m: float = unit("m", 1.0, "cell side of P_map (§4.3.3)")
    clearance_m: float = unit("m", 0.0, "box footprints grown by this before blocking cells (Assumption 2.1)")
    prior: str = unit("", "open_space", "initial P_map: 'open_space' (Assumption 2.2) or 'uniform'")
    neighbourhood_cells: int = unit("cells", 3, "side k of the k x k free-cell count of the open-space prior")
    discount_fraction: float = unit("", 0.05, "discounted cells are set to this fraction of 1/N_free")
    marker_side_m: float = unit("m", 0.19, "robot ArUco side (§4.3)")
    min_marker_side_px: float = unit("px", 15.0, "shortest projected side from which a marker counts as seen")
    target_height_m: float = unit("m", 0.09, "height of the robot's top (marker plane) above the floor")
    collaborative_radius_m: float = unit("m", 1.5, "DiscountArea radius around a collaborative robot")
    robot_ids: tuple[int, ...] = unit("", (21, 22, 23, 24, 25, 26), "marker ids of ground robots")
    robot_speed_m_s: float = unit("m/s", 0.3, "robot speed for the re-entry spread (§4.3)")
    reentry_min_sigma_m: float = unit("m", 0.5, "smallest σ of the re-entry distribution")
    occlusion: bool = unit("", True, "skip cells a known box hides from the camera")
    self_clearance_m: float = unit("m", 0.1, "first horizontal metres of a sight line not tested (own mount)")
    tie_tolerance: float = unit("", 1e-9, "relative probability difference counted as a tie")

    def __post_init__(self) -> None:
        owner = "ProbabilisticSearchParams"
        check_positive(owner, resolution_m=self.resolution_m, marker_side_m=self.marker_side_m,
                       min_marker_side_px=self.min_marker_side_px, reentry_min_sigma_m=self.reentry_min_sigma_m)
        check_non_negative(owner, clearance_m=self.clearance_m, target_height_m=self.target_height_m,
                           collaborative_radius_m=self.collaborative_radius_m, robot_speed_m_s=self.robot_speed_m_s,
                           self_clearance_m=self.self_clearance_m, tie_tolerance=self.tie_tolerance)
        if self.prior not in ("open_space", "uniform"):
            raise ValueError(f"{owner}.prior must be 'open_space' or 'uniform', got {self.prior!r}")
        if not (isinstance(self.neighbourhood_cells, int) and self.neighbourhood_cells >= 1
                and self.neighbourhood_cells % 2 == 1):
            raise ValueError(f"{owner}.neighbourhood_cells must be an odd integer >= 1, "
                             f"got {self.neighbourhood_cells!r}")
        if not 0.0 <= self.discount_fraction < 1.0:
            raise ValueError(f"{owner}.discount_fraction must be in [0, 1), got {self.discount_fraction!r}")


@dataclass(frozen=True)
class RobotSighting:
    """A ground robot's marker located in ``map`` (eq. 4.26) [m] from camera ``frame_id``."""

    marker_id: int
    position_m: Array
    frame_id: str
    range_m: float


@dataclass(frozen=True)
class SearchOutcome:
    """Result of one Algorithm 2 step: the ``(x, y)`` waypoint in ``map`` [m] (the intruder's position when
    found, else BestWaypoint), the intruder sighting or None, the collaborative robots seen, the number of
    cells decreased in this step."""

    waypoint_xy: tuple[float, float]
    intruder: RobotSighting | None = None
    collaborative: tuple[RobotSighting, ...] = field(default_factory=tuple)
    discounted_cells: int = 0

    @property
    def intruder_found(self) -> bool:
        return self.intruder is not None


# ---------------------------------------------------------------- Algorithm 2

class ProbabilisticSearch:
    """Algorithm 2 on the known map (module docstring).

    Args:
        known_map: the briefing's map (boxes, field bounds); nothing else of the arena is read.
        cameras: optical ``frame_id`` → ``SearchCamera``.
        collaborative_ids: the two robot ids announced before the round.
        params: ``ProbabilisticSearchParams``.
    """

    def __init__(self, known_map: KnownMap, cameras: Mapping[str, SearchCamera], collaborative_ids: Iterable[int],
                 params: ProbabilisticSearchParams | None = None) -> None:
        self.params = p = params or ProbabilisticSearchParams()
        self.cameras = dict(cameras)
        self.collaborative_ids = frozenset(int(i) for i in collaborative_ids)
        if not self.collaborative_ids <= set(p.robot_ids):
            raise ValueError(f"collaborative ids {sorted(self.collaborative_ids)} must be robot ids {p.robot_ids}")
        self.known_map = known_map
        self.grid = GridSpec.covering(known_map.lower_m[:2], known_map.upper_m[:2], p.resolution_m)
        self.free = free_cells(known_map, self.grid, p.clearance_m)
        self.n_free = int(self.free.sum())
        if self.n_free == 0:
            raise ValueError("ProbabilisticSearch: the known map leaves no free cell")
        self.centers = np.stack(np.meshgrid(self.grid.centers(0), self.grid.centers(1), indexing="ij"), axis=-1)
        self._boxes = np.asarray(known_map.corner_boxes(), float).reshape(-1, 6)
        self._free_rows = self.free.tolist()
        self._centers_flat = self.centers.reshape(-1, 2)
        self._R_BC = {k: quat_to_rotmat(c.T_BC.rotation) for k, c in self.cameras.items()}
        self.discount_value = p.discount_fraction / self.n_free
        self.prior = open_space_prior(self.free, p.neighbourhood_cells) if p.prior == "open_space" \
            else self.free / self.n_free
        self.P = self.prior.copy()
        self.last_sighting: tuple[int, Array] | None = None  # (t_us, t_MT) of the intruder

    # -- the map
    def reset(self, weights: ArrayLike | None = None) -> None:
        """``P_map`` back to the prior, or to ``weights`` ``[ix, iy]`` (≥ 0) restricted to the free cells."""
        if weights is None:
            self.P = self.prior.copy()
            return
        w = np.asarray(weights, float)
        if w.shape != self.grid.shape or not np.all(np.isfinite(w)) or np.any(w < 0):
            raise ValueError(f"weights must be finite, >= 0 and of shape {self.grid.shape}")
        w = w * self.free
        if w.sum() <= 0:
            raise ValueError("weights put no mass on a free cell")
        self.P = w / w.sum()

    def is_intruder(self, marker_id: int) -> bool:
        """A robot id (``robot_ids``) that is not one of the announced collaborative ids."""
        return marker_id in self.params.robot_ids and marker_id not in self.collaborative_ids

    # -- Algorithm 2 building blocks
    def discount_area(self, t_MT: ArrayLike, radius_m: float | None = None) -> int:
        """DiscountArea: free cells within ``radius_m`` (default ``collaborative_radius_m``) of ``t_MT``."""
        r = self.params.collaborative_radius_m if radius_m is None else radius_m
        xy = np.asarray(t_MT, float).reshape(-1)[:2]
        mask = (np.hypot(*(self.centers - xy).transpose(2, 0, 1)) <= r + 1e-9) & self.free
        return self._apply(mask)

    def fov_cells(self, camera: SearchCamera, T_MC: Transform, zoom: float = 1.0) -> NDArray[np.bool_]:
        """The cells DiscountCameraFovs would discount for ``camera`` at pose ``T_MC`` (module docstring)."""
        mask = np.zeros(self.grid.shape, bool)
        cells = self._fov_cells(camera, T_MC.translation, quat_to_rotmat(T_MC.rotation), zoom)
        if cells:
            mask[tuple(np.array(cells).T)] = True
        return mask

    def _fov_cells(self, camera: SearchCamera, pos: Array, R_MC: Array, zoom: float) -> list[tuple[int, int]]:
        p, g = self.params, self.grid
        h = float(pos[2]) - p.target_height_m
        d_plus = far_distance(h, camera.focal_px(zoom), p.marker_side_m, p.min_marker_side_px)
        if math.isnan(d_plus):
            return []
        res, (ox, oy), (nx, ny) = g.resolution_m, g.origin_m, g.shape
        x, y = float(pos[0]), float(pos[1])
        i0, j0 = math.floor((x - ox) / res), math.floor((y - oy) / res)
        ax, ay, az = (float(v) for v in R_MC[:, 2])
        horiz = math.hypot(ax, ay)
        if camera.role is CameraRole.DOWN or horiz < 1e-9:
            inside = 0 <= i0 < nx and 0 <= j0 < ny
            return [(i0, j0)] if inside and self._free_rows[i0][j0] else []
        pitch, vfov = math.atan2(-az, horiz), camera.vfov_at(zoom)
        d_lo = near_distance(h, pitch, vfov)
        d_hi = min(d_plus, top_edge_distance(h, pitch, vfov))
        if not d_lo <= d_hi:
            return []
        si, sj = _OCTANT_STEPS[round_heading_45(math.atan2(ay, ax))]
        cells = []
        for n in range(int(d_hi / (res * math.hypot(si, sj))) + 2):
            i, j = i0 + n * si, j0 + n * sj
            if 0 <= i < nx and 0 <= j < ny and self._free_rows[i][j] \
                    and d_lo <= math.hypot(ox + (i + 0.5) * res - x, oy + (j + 0.5) * res - y) <= d_hi:
                cells.append((i, j))
        if p.occlusion and cells:
            c = np.array(cells)
            targets = np.column_stack([g.center_of(c), np.full(len(c), p.target_height_m)])
            clear = sight_lines_clear(pos, targets, self._boxes, p.self_clearance_m)
            cells = [cell for cell, ok in zip(cells, clear, strict=True) if ok]
        return cells

    def discount_camera_fov(self, camera: SearchCamera, T_MC: Transform, zoom: float = 1.0) -> int:
        """DiscountCameraFovs for one camera at ``T_MC``; returns the number of cells discounted."""
        return self._apply_cells(self._fov_cells(camera, T_MC.translation, quat_to_rotmat(T_MC.rotation), zoom))

    def best_waypoint(self, drone_xy: ArrayLike) -> tuple[float, float]:
        """BestWaypoint, eq. 4.27: the centre [m] of the most probable cell, ties to the one nearest ``drone_xy``."""
        flat = self.P.ravel()
        ties = np.flatnonzero(flat >= flat.max() * (1.0 - self.params.tie_tolerance))  # lowest (ix, iy) first
        k = int(ties[0])
        if len(ties) > 1:
            c = self._centers_flat[ties] - np.asarray(drone_xy, float).reshape(-1)[:2]
            k = int(ties[int(np.argmin(c[:, 0] ** 2 + c[:, 1] ** 2))])
        return float(self._centers_flat[k, 0]), float(self._centers_flat[k, 1])

    def reenter(self, t_us: int, last_xy: ArrayLike | None = None, last_seen_us: int | None = None) -> None:
        """Back to exploration after the intruder is lost: ``P ∝ exp(−d²/2σ²)`` over the free cells around
        ``last_xy`` (default: the last sighting ``update`` saw), ``σ = max(σ_min, v_robot (t − t_seen))``."""
        if last_xy is None or last_seen_us is None:
            if self.last_sighting is None:
                raise ValueError("reenter needs last_xy and last_seen_us: no intruder sighting recorded")
            seen_us, seen = self.last_sighting
            last_xy = seen[:2] if last_xy is None else last_xy
            last_seen_us = seen_us if last_seen_us is None else last_seen_us
        p = self.params
        sigma = max(p.reentry_min_sigma_m, p.robot_speed_m_s * max(0.0, (int(t_us) - int(last_seen_us)) * 1e-6))
        d2 = np.sum((self.centers - np.asarray(last_xy, float).reshape(-1)[:2]) ** 2, axis=-1)
        d2 = d2 - d2[self.free].min()  # the nearest free cell gets exp(0): no underflow to an empty map
        self.reset(np.where(self.free, np.exp(-d2 / (2 * sigma**2)), 0.0))

    def note_sighting(self, t_us: int, t_MT: ArrayLike) -> None:
        """Record the intruder at ``t_MT`` [m] (e.g. the tracking KF's estimate) for ``reenter``."""
        self.last_sighting = (int(t_us), np.asarray(t_MT, float).reshape(-1)[:3].copy())

    # -- the step
    def update(self, t_us: int, T_MB: Transform, frames: Sequence[CameraFrame]) -> SearchOutcome:
        """One pass of Algorithm 2 over the frames processed since the last call.

        Args:
            t_us: time stamp [µs] (kept with an intruder sighting for ``reenter``).
            T_MB: the drone's map-frame pose (localization output) for frames without their own ``T_MB``; its
                position breaks BestWaypoint ties.
            frames: every image processed since the last call, with or without detections (a frame without a
                robot marker is what discounts its field of view, lines 3–6).

        Returns:
            ``SearchOutcome``: with ``intruder`` set (lines 8–11, ``P_map`` untouched) or the BestWaypoint after
            the DiscountArea (lines 13–16) and DiscountCameraFovs (lines 4–6) of every frame.
        Raises:
            KeyError: a frame of a camera the search was not given.
        """
        intruders, located = [], []
        R_MB = quat_to_rotmat(T_MB.rotation)
        for frame in frames:
            cam = self.cameras.get(frame.frame_id)
            if cam is None:
                raise KeyError(f"ProbabilisticSearch: unknown camera frame {frame.frame_id!r}")
            T_body = Transform.identity() if cam.fixed_in_map else (T_MB if frame.T_MB is None else frame.T_MB)
            T_BC = cam.T_BC if frame.T_BC is None else frame.T_BC
            robots = [d for d in frame.detections if d.marker_id in self.params.robot_ids]
            sightings = [RobotSighting(d.marker_id, camera_to_map(d.pose.position, T_body, T_BC), frame.frame_id,
                                       float(np.linalg.norm(d.pose.position))) for d in robots if d.pose is not None]
            intruders += [s for s in sightings if self.is_intruder(s.marker_id)]
            located.append((frame, cam, T_body, T_BC, robots, sightings))
        if intruders:
            best = min(intruders, key=lambda s: s.range_m)
            self.note_sighting(t_us, best.position_m)
            return SearchOutcome((float(best.position_m[0]), float(best.position_m[1])), best)
        n, collaborative = 0, []
        for frame, cam, T_body, T_BC, robots, sightings in located:
            if not robots:  # p_MC = p_MB + R_MB t_BC, R_MC = R_MB R_BC (eq. 1.1)
                R_body = np.eye(3) if cam.fixed_in_map else (R_MB if T_body is T_MB
                                                             else quat_to_rotmat(T_body.rotation))
                R_BC = self._R_BC[frame.frame_id] if frame.T_BC is None else quat_to_rotmat(T_BC.rotation)
                pos = T_body.translation + R_body @ T_BC.translation
                n += self._apply_cells(self._fov_cells(cam, pos, R_body @ R_BC, frame.zoom))
            for s in sightings:
                collaborative.append(s)
                n += self.discount_area(s.position_m)
        return SearchOutcome(self.best_waypoint(T_MB.translation), None, tuple(collaborative), n)

    def _apply(self, mask: NDArray[np.bool_]) -> int:
        if mask.any():
            self.P = discount(self.P, mask, self.discount_value)
        return int(mask.sum())

    def _apply_cells(self, cells: list[tuple[int, int]]) -> int:
        if not cells:
            return 0
        mask = np.zeros(self.grid.shape, bool)
        mask[tuple(np.array(cells).T)] = True
        return self._apply(mask)
