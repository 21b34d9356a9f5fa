"""World content beyond boxes and pads: ground robots, markers on building sides, the carrier drone target and
the fixed pan-tilt-zoom camera (thesis §4.3, §4.4, §5.2; ARENAS.md). Frozen, validated dataclasses; the
MuJoCo bodies are written by ``sim.world_content`` and moved by ``sim.actors`` / ``sim.ptz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavgnc.core.reward_label import REWARD_LABEL, check_reward_string
from uavgnc.sim.markers import parse_marker
from uavgnc.sim.spec_checks import RGBA, SpecError, _name, _number, _rgba, _set, _vector

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]
FACES = ("north", "south", "east", "west")
TRAJECTORIES = ("circle", "line", "hover")
RESOLUTION_NAMES = ("QQVGA", "QVGA", "VGA", "WVGA", "HD720")


def _marker(owner: str, v: object) -> str:
    if not isinstance(v, str):
        raise SpecError(owner, "marker", "must be a string like 'aruco:21'", v)
    try:
        parse_marker(v)
    except ValueError as e:
        raise SpecError(owner, "marker", str(e).split(",")[0], v) from None
    return v


@dataclass(frozen=True)
class GroundRobot:
    """A vacuum-cleaner robot wandering by random bouncing inside a rectangle (§4.3: Ø 0.35 m, ~0.3 m/s,
    a unique 19 cm ArUco, ids 21–26, on its top). Bodies ``robot:<name>``.

    Attributes:
        name: unique among the robots.
        region_min_xy, region_max_xy: corners of the confining region in ``map`` [m]; the whole footprint
            stays inside.
        marker: the marker on its top (``aruco:21`` …).
        speed_m_s: constant ground speed [m/s] (§4.3: about 0.3).
        radius_m, height_m: body cylinder [m] (§4.3: Ø 0.35 m; height assumed 0.09 m, a vacuum cleaner).
        marker_size_m: ArUco side [m] (§4.3: 0.19).
        label: text printed under the marker (the intruder's 10-digit reward string, ARENAS.md), "" = none.
        turn_rate_hz: mean rate of spontaneous random heading changes [1/s] (assumed 0.1: mostly straight runs).
        bounce_jitter_rad: half-width of the uniform random deviation added to a specular bounce [rad].
        rgba: body colour.
    """

    name: str
    region_min_xy: Vec2
    region_max_xy: Vec2
    marker: str = "aruco:21"
    speed_m_s: float = 0.3
    radius_m: float = 0.175
    height_m: float = 0.09
    marker_size_m: float = 0.19
    label: str = ""
    turn_rate_hz: float = 0.1
    bounce_jitter_rad: float = 0.5
    rgba: RGBA = (0.12, 0.12, 0.14, 1.0)

    def __post_init__(self) -> None:
        owner = f"robot {self.name!r}"
        _set(self, name=_name(owner, self.name), region_min_xy=_vector(owner, "region_min_xy", self.region_min_xy, 2),
             region_max_xy=_vector(owner, "region_max_xy", self.region_max_xy, 2), marker=_marker(owner, self.marker),
             speed_m_s=_number(owner, "speed_m_s", self.speed_m_s, ge=0.0),
             radius_m=_number(owner, "radius_m", self.radius_m, gt=0.0),
             height_m=_number(owner, "height_m", self.height_m, gt=0.0),
             marker_size_m=_number(owner, "marker_size_m", self.marker_size_m, gt=0.0),
             turn_rate_hz=_number(owner, "turn_rate_hz", self.turn_rate_hz, ge=0.0),
             bounce_jitter_rad=_number(owner, "bounce_jitter_rad", self.bounce_jitter_rad, ge=0.0),
             rgba=_rgba(owner, "rgba", self.rgba))
        if not isinstance(self.label, str):
            raise SpecError(owner, "label", "must be a string", self.label)
        if self.label:
            try:
                check_reward_string(self.label)
            except ValueError as e:
                raise SpecError(owner, "label", str(e).split(",")[0], self.label) from None
        if self.marker_size_m > 2 * self.radius_m * 0.8:
            raise SpecError(owner, "marker_size_m", f"must fit on the top (<= {1.6 * self.radius_m:g})",
                            self.marker_size_m)
        for i in range(2):
            if self.region_max_xy[i] - self.region_min_xy[i] < 2 * self.radius_m:
                raise SpecError(owner, "region_max_xy", f"must leave room for the {2 * self.radius_m:g} m robot "
                                f"beyond region_min_xy {self.region_min_xy}", self.region_max_xy)

    @property
    def centre_bounds(self) -> tuple[Vec2, Vec2]:
        """(min, max) of the robot centre [m]: the region shrunk by the radius."""
        r = self.radius_m
        return ((self.region_min_xy[0] + r, self.region_min_xy[1] + r),
                (self.region_max_xy[0] - r, self.region_max_xy[1] - r))

    @property
    def top_plate_m(self) -> tuple[float, float]:
        """White top plate (x, y) [m] carrying the marker (and the label under it, ``core.reward_label``)."""
        return REWARD_LABEL.plate_size_m(self.marker_size_m, len(self.label))


@dataclass(frozen=True)
class WallMarker:
    """A marker fixed on a vertical face of a box (§4.4: ArUco 15, 0.15 m, on a building side). Geom
    ``wallmarker:<name>``.

    Attributes:
        name: unique among the wall markers.
        box: name of the box it is glued on.
        face: ``north`` (+y), ``south``, ``east`` (+x) or ``west`` face of that box.
        marker: e.g. ``aruco:15``.
        marker_size_m: [m] (§4.4: 0.15).
        offset_m: horizontal offset of its centre from the face centre [m], along +x on north/south faces,
            along +y on east/west faces.
        z_m: height of its centre [m].
    """

    name: str
    box: str
    face: str = "south"
    marker: str = "aruco:15"
    marker_size_m: float = 0.15
    offset_m: float = 0.0
    z_m: float = 1.0

    def __post_init__(self) -> None:
        owner = f"wall marker {self.name!r}"
        _set(self, name=_name(owner, self.name), marker=_marker(owner, self.marker),
             marker_size_m=_number(owner, "marker_size_m", self.marker_size_m, gt=0.0),
             offset_m=_number(owner, "offset_m", self.offset_m), z_m=_number(owner, "z_m", self.z_m, gt=0.0))
        if self.face not in FACES:
            raise SpecError(owner, "face", f"must be one of {', '.join(FACES)}", self.face)
        if not isinstance(self.box, str) or not self.box:
            raise SpecError(owner, "box", "must name a box", self.box)


@dataclass(frozen=True)
class CarrierSpec:
    """The kinematic CARRIER-1 target of the air-to-air landing (§5.2, Table 2.8), body ``carrier``.

    Attributes:
        trajectory: ``circle`` (radius ``radius_m`` about ``center_m`` at ``omega_rad_s``), ``line``
            (back and forth between ``line_start_xy`` and ``line_end_xy`` at ``speed_m_s``) or ``hover``
            (still at ``center_m``).
        center_m: circle centre / hover point of the carrier's CoM [m] (§5.2: (0, 0, 1)).
        radius_m: [m] (§5.2: 1). omega_rad_s: [rad/s] (§5.2: 0.2, counter-clockwise seen from above).
        phase_rad: angle of the start point on the circle (0 = +x of the centre) [rad].
        line_start_xy, line_end_xy: ends of the line [m], flown at height ``center_m[2]``.
        speed_m_s: line speed [m/s] (§5.2: 0.4).
        yaw_rad: constant heading [rad].
        marker: marker on the top plate; marker_size_m [m] (§5.2: 0.19). The id is our choice (0), not in
            the thesis.
    """

    trajectory: str = "circle"
    center_m: Vec3 = (0.0, 0.0, 1.0)
    radius_m: float = 1.0
    omega_rad_s: float = 0.2
    phase_rad: float = 0.0
    line_start_xy: Vec2 = (-2.0, 0.0)
    line_end_xy: Vec2 = (2.0, 0.0)
    speed_m_s: float = 0.4
    yaw_rad: float = 0.0
    marker: str = "aruco:0"
    marker_size_m: float = 0.19

    def __post_init__(self) -> None:
        owner = "carrier"
        if self.trajectory not in TRAJECTORIES:
            raise SpecError(owner, "trajectory", f"must be one of {', '.join(TRAJECTORIES)}", self.trajectory)
        _set(self, center_m=_vector(owner, "center_m", self.center_m, 3),
             radius_m=_number(owner, "radius_m", self.radius_m, ge=0.0),
             omega_rad_s=_number(owner, "omega_rad_s", self.omega_rad_s), phase_rad=_number(owner, "phase_rad",
                                                                                           self.phase_rad),
             line_start_xy=_vector(owner, "line_start_xy", self.line_start_xy, 2),
             line_end_xy=_vector(owner, "line_end_xy", self.line_end_xy, 2),
             speed_m_s=_number(owner, "speed_m_s", self.speed_m_s, ge=0.0), yaw_rad=_number(owner, "yaw_rad",
                                                                                          self.yaw_rad),
             marker=_marker(owner, self.marker), marker_size_m=_number(owner, "marker_size_m", self.marker_size_m,
                                                                       gt=0.0))
        if self.center_m[2] <= 0.0:
            raise SpecError(owner, "center_m", "must have a height > 0", self.center_m)
        if self.trajectory == "line" and self.line_start_xy == self.line_end_xy:
            raise SpecError(owner, "line_end_xy", "must differ from line_start_xy", self.line_end_xy)


@dataclass(frozen=True)
class PtzSpec:
    """The fixed pan-tilt-zoom ground camera on a pole (ARENAS.md: at (9.8, −4.8, 2.8), controlled by the
    team's ground station; §4.3–4.4). Camera ``ptz`` on the mocap body ``ptz``, mount geom ``pole:ptz-mount``.

    Its optics are not in the thesis; ARENAS.md sets our defaults: pan ±170° (about ``pan_home_rad``), tilt −90°
    to +10° (here: ``tilt_rad`` from −10° to 90° below the horizontal), zoom 1–10× (horizontal field of view 60°
    → 6°), 1280 × 720 (square pixels: 60° × 35.98°) at 10 Hz, 0.2 s from image to the companion (0.1 s of
    capture and processing on the ground station, ``latency_s``, plus the link's 0.1 s).

    Attributes:
        position_m: optical centre [m] in ``map``.
        hfov_rad, vfov_rad: full fields of view at zoom 1 [rad].
        max_zoom: largest zoom factor (the focal length scales with the zoom).
        pan_rad, tilt_rad: initial pan (ENU azimuth of the optical axis, 0 = east, + counter-clockwise) and
            tilt (below the horizontal) [rad]; default (None): toward the field centre from ``position_m``,
            20° down.
        resolution: one of QQVGA, QVGA, VGA, WVGA, HD720. rate_hz: frame rate [Hz].
        mount_radius_m: radius of the mounting pole [m].
        pan_home_rad, pan_range_rad: the pan reaches ``pan_home_rad ± pan_range_rad`` [rad] (ARENAS.md ±170°
            about the direction of the field centre; None: that direction from ``position_m``).
        tilt_min_rad, tilt_max_rad: tilt limits below the horizontal [rad] (ARENAS.md: +10° up, 90° down).
        latency_s: capture to the ground station's detections [s].
    """

    position_m: Vec3 = (9.8, -4.8, 2.8)
    hfov_rad: float = math.radians(60.0)
    vfov_rad: float = 2 * math.atan(9 / 16 * math.tan(math.radians(30.0)))
    max_zoom: float = 10.0
    pan_rad: float | None = None
    tilt_rad: float = math.radians(20.0)
    resolution: str = "HD720"
    rate_hz: float = 10.0
    mount_radius_m: float = 0.03
    pan_home_rad: float | None = None
    pan_range_rad: float = math.radians(170.0)
    tilt_min_rad: float = math.radians(-10.0)
    tilt_max_rad: float = math.radians(90.0)
    latency_s: float = 0.1

    def __post_init__(self) -> None:
        owner = "ptz"
        _set(self, position_m=_vector(owner, "position_m", self.position_m, 3))
        toward_centre = math.atan2(-self.position_m[1], -self.position_m[0])
        if self.pan_rad is None:
            _set(self, pan_rad=toward_centre)
        if self.pan_home_rad is None:
            _set(self, pan_home_rad=toward_centre)
        _set(self,
             hfov_rad=_number(owner, "hfov_rad", self.hfov_rad, gt=0.0),
             vfov_rad=_number(owner, "vfov_rad", self.vfov_rad, gt=0.0),
             max_zoom=_number(owner, "max_zoom", self.max_zoom, ge=1.0), pan_rad=_number(owner, "pan_rad",
                                                                                       self.pan_rad),
             tilt_rad=_number(owner, "tilt_rad", self.tilt_rad), rate_hz=_number(owner, "rate_hz", self.rate_hz,
                                                                                 gt=0.0),
             mount_radius_m=_number(owner, "mount_radius_m", self.mount_radius_m, gt=0.0),
             pan_home_rad=_number(owner, "pan_home_rad", self.pan_home_rad),
             pan_range_rad=_number(owner, "pan_range_rad", self.pan_range_rad, ge=0.0),
             tilt_min_rad=_number(owner, "tilt_min_rad", self.tilt_min_rad),
             tilt_max_rad=_number(owner, "tilt_max_rad", self.tilt_max_rad),
             latency_s=_number(owner, "latency_s", self.latency_s, ge=0.0))
        if not -math.pi / 2 <= self.tilt_min_rad <= self.tilt_max_rad <= math.pi / 2:
            raise SpecError(owner, "tilt_max_rad", "tilt limits must satisfy -pi/2 <= tilt_min_rad <= tilt_max_rad "
                            "<= pi/2", (self.tilt_min_rad, self.tilt_max_rad))
        if self.hfov_rad >= math.pi or self.vfov_rad >= math.pi:
            raise SpecError(owner, "hfov_rad", "fields of view must be < pi", (self.hfov_rad, self.vfov_rad))
        if self.resolution not in RESOLUTION_NAMES:
            raise SpecError(owner, "resolution", f"must be one of {', '.join(RESOLUTION_NAMES)}", self.resolution)
        if self.position_m[2] <= 0.0:
            raise SpecError(owner, "position_m", "must be above the floor", self.position_m)


def carrier_state(c: CarrierSpec, t_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Position [m] and velocity [m/s] of the carrier's CoM in ``map`` at time ``t_s`` [s] (§5.2)."""
    cz = c.center_m[2]
    if c.trajectory == "circle":
        a = c.phase_rad + c.omega_rad_s * t_s
        p = np.array([c.center_m[0] + c.radius_m * math.cos(a), c.center_m[1] + c.radius_m * math.sin(a), cz])
        v = c.radius_m * c.omega_rad_s * np.array([-math.sin(a), math.cos(a), 0.0])
        return p, v
    if c.trajectory == "line":
        a, b = np.array(c.line_start_xy), np.array(c.line_end_xy)
        length = float(np.linalg.norm(b - a))
        u = (b - a) / length
        d = (c.speed_m_s * t_s) % (2 * length)
        xy, vxy = (a + u * d, c.speed_m_s * u) if d < length else (b - u * (d - length), -c.speed_m_s * u)
        return np.array([*xy, cz]), np.array([*vxy, 0.0])
    return np.array(c.center_m, dtype=float), np.zeros(3)
