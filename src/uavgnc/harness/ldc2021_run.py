"""One LDC 2021 round in the closed loop (ARENAS.md "LDC 2021", thesis §4.3): the round's world, ROG-2 on EKF2 +
drifting VO with the marker-map localization, the mission state machine (``mission.ldc2021``), the ground
station with the PTZ (``harness.ground_station_link``), the down camera's reward pictures
(``harness.reward_camera``) and the referee (``harness.ldc2021_referee``, the only reader of ground truth).

``build_ldc2021_round(arena, seed, params)`` draws the round (``harness.ldc2021_round``), builds the briefing
from the arena file and the round alone, and wires the nodes; ``Ldc2021RoundRun.run()`` flies it and returns
the score sheet with the run's figures.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from uavgnc.core.detections import TextReading
from uavgnc.core.rng import component_rng
from uavgnc.core.transforms import Transform
from uavgnc.core.vo_model import VoErrorModel
from uavgnc.harness.ground_station_link import PTZ_FRAMES_TOPIC, SIGHTINGS_TOPIC, GroundStationNode, ptz_briefing
from uavgnc.harness.ldc2021_referee import Ldc2021Observer, ScoreSheet, pads_from_arena
from uavgnc.harness.ldc2021_round import Ldc2021Round, RoundRules, draw_round, round_arena
from uavgnc.harness.localization_run import (
    LocalizationRun,
    LocalizationRunParams,
    build_marker_localization_run,
    camera_extrinsics,
    localization_metrics,
)
from uavgnc.harness.loop import RunResult
from uavgnc.harness.reward_camera import READING_TOPIC, RewardCameraNode
from uavgnc.harness.sensing import SensorRig
from uavgnc.harness.world_knowledge import known_map
from uavgnc.mission.ground_station import GroundStation, plan_ptz_views
from uavgnc.mission.ldc2021 import PICTURE_TOPIC, Ldc2021Briefing, Ldc2021Mission, Ldc2021Params
from uavgnc.mission.pad_landing import LandingPad
from uavgnc.mission.probabilistic_search import CameraRole, SearchCamera
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.markers import parse_marker
from uavgnc.sim.vehicles import vehicle_spec
from uavgnc.sim.world_content import ptz_camera_spec

BATTERY_TOPIC = "/fmu/out/battery_status"
PICTURE_RATE_HZ = 10.0
"""The down camera's pictures of the reward label are taken (and read) at this rate [Hz]."""


@dataclass(frozen=True)
class Ldc2021RunParams:
    """What a round flies: vehicle, length [s], perception mode, the mission's settings, the round's given facts
    (None: drawn from the seed).

    ``perception="rendered"``: every image the stack uses is a MuJoCo frame through OpenCV — the drone's marker
    detections (``harness.sensing``: the cameras of ``rendered_cameras``, None: all; the others stay in the
    fast mode), the ground station's PTZ and the reward pictures; ``"fast"``: the geometric detectors.
    """

    vehicle: str = "rog2"
    duration_s: float = 1800.0
    perception: str = "fast"
    rendered_cameras: tuple[str, ...] | None = None
    mission: Ldc2021Params = field(default_factory=Ldc2021Params)
    rules: RoundRules = field(default_factory=RoundRules)
    takeoff_pad: str | None = None
    reward: str | None = None
    collaborative_ids: tuple[int, int] | None = None
    vo_model: VoErrorModel = field(default_factory=VoErrorModel)  # the ZED's and the marker KF's (core.vo_model)
    vo_drift_scale: float = 1.0  # × the model's drift (the filter is told)

    def __post_init__(self) -> None:
        if self.perception not in ("fast", "rendered"):
            raise ValueError(f"perception must be 'fast' or 'rendered', got {self.perception!r}")


def briefing_for(arena: ArenaSpec, rnd: Ldc2021Round, vehicle: str, battery_topic: str | None) -> Ldc2021Briefing:
    """What the team is told: the arena file's known map and pads, the round's collaborative ids, the PTZ pose,
    the vehicle's cameras (and the topics its messages arrive on)."""
    kmap = known_map(arena)
    pads = {}
    for pad in arena.pads:
        kind, payload = parse_marker(pad.marker) if pad.marker else ("", "")
        if kind == "aruco":
            pads[int(payload)] = LandingPad(float(pad.center_xy[0]), float(pad.center_xy[1]), float(pad.z),
                                            int(payload), float(pad.marker_size_m), float(pad.size))
    cams = vehicle_cameras(vehicle)
    extrinsics = camera_extrinsics(vehicle)
    search = {c.frame_id: SearchCamera(CameraRole.DOWN if c.pitch_down_rad > 1.2 else CameraRole.OBLIQUE,
                                       extrinsics[c.frame_id], c.vfov_rad, c.height_px) for c in cams}
    ptz = arena.ptz
    if ptz is None:
        raise ValueError(f"arena {arena.name!r} has no PTZ camera: LDC 2021 rounds need one")
    search["ptz_optical"] = SearchCamera(CameraRole.OBLIQUE, Transform.identity(), ptz.vfov_rad,
                                         ptz_camera_spec(ptz).height_px, fixed_in_map=True)
    down = next((c for c in cams if c.pitch_down_rad > 1.2), None)
    if down is None:
        raise ValueError(f"vehicle {vehicle!r} has no downward camera: the pad landings need one")
    v = vehicle_spec(vehicle)
    return Ldc2021Briefing(
        known_map=kmap, pads=pads, collaborative_ids=rnd.collaborative_ids, cameras=extrinsics,
        search_cameras=search,
        marker_topics={c.frame_id: SensorRig.detections_topic(c.name, "markers") for c in cams},
        down_frame_id=down.frame_id, reading_topic=READING_TOPIC, sighting_topic=SIGHTINGS_TOPIC,
        ptz_frame_topic=PTZ_FRAMES_TOPIC, battery_topic=battery_topic,
        ptz_position_m=tuple(float(x) for x in ptz.position_m), rest_height_m=-v.layout().foot_bottom_z,
        hover_endurance_s=float(v.hover_endurance_s))


@dataclass
class Ldc2021RoundRun:
    """A built round: the round's facts, its world, the localization run (loop, flight), the mission and nodes."""

    round: Ldc2021Round
    arena: ArenaSpec
    run: LocalizationRun
    mission: Ldc2021Mission
    ground_station: GroundStationNode
    reward_camera: RewardCameraNode
    observer: Ldc2021Observer
    pictures: list[TextReading] = field(default_factory=list)

    def fly(self, progress: Callable[[float, float], None] | None = None) -> tuple[RunResult, ScoreSheet, dict]:
        """Fly the round; returns the run result, the score sheet and the metrics (score sheet + figures)."""
        result = self.run.run(progress=progress)
        self.ground_station.close()
        self.reward_camera.close()
        loc = localization_metrics(self.run, result)
        sheet = self.observer.score_sheet(result, float(loc.get("loc_rmse_horizontal_m", math.nan)))
        m = self.mission
        metrics = {**sheet.to_dict(), "round": self.round.to_dict(),
                   "states": [[t.t_us * 1e-6, t.state, t.reason] for t in m.transitions],
                   "readings_retaken": m.readings_retaken,
                   "expected_score": m.sequence.expected_score if m.sequence else math.nan,
                   "mission_landings": m.landings, "ptz_frames": self.ground_station.frames,
                   "ptz_sightings": self.ground_station.station.sightings_sent,
                   **{k: v for k, v in loc.items() if k not in sheet.to_dict()}}
        return result, sheet, metrics


def build_ldc2021_round(arena: ArenaSpec, seed: int, params: Ldc2021RunParams | None = None) -> Ldc2021RoundRun:
    """Draw round ``seed`` on ``arena`` and wire its closed loop (see the module docstring)."""
    p = params or Ldc2021RunParams()
    rnd = draw_round(arena, seed, takeoff_pad=p.takeoff_pad, reward=p.reward,
                     collaborative_ids=p.collaborative_ids, rules=p.rules)
    world = round_arena(arena, rnd)
    briefing = briefing_for(world, rnd, p.vehicle, BATTERY_TOPIC)
    mission = Ldc2021Mission(briefing, p.mission)
    lp = LocalizationRunParams(vehicle=p.vehicle, duration_s=p.duration_s, seed=seed, perception=p.perception,
                               rendered_cameras=p.rendered_cameras, vo_model=p.vo_model,
                               vo_drift_scale=p.vo_drift_scale)
    run = build_marker_localization_run(world, lp, mission=mission)
    loop = run.loop
    station_b = ptz_briefing(loop.sim)
    station = GroundStation(plan_ptz_views(briefing.known_map, station_b), station_b)
    rendered = p.perception == "rendered"
    gs = GroundStationNode(loop.sim, station, loop.bus, component_rng(seed, "ptz_detector"), rendered=rendered)
    loop.scheduler.add("ground_station", station_b.rate_hz, gs.step)
    down = next(c for c in vehicle_cameras(p.vehicle) if c.frame_id == briefing.down_frame_id)
    reward = RewardCameraNode(loop.sim, down, loop.actors, loop.bus, component_rng(seed, "reward_reader"),
                              rendered=rendered)
    loop.scheduler.add("reward_camera", PICTURE_RATE_HZ, reward.step)
    observer = Ldc2021Observer(loop, pads_from_arena(world), rnd.reward)
    built = Ldc2021RoundRun(rnd, world, run, mission, gs, reward, observer)

    def on_picture(msg: TextReading) -> None:  # the ground station receives the picture: the judges look at it
        built.pictures.append(msg)
        observer.picture_sent(loop.scheduler.now_us * 1e-6, reward.readable_at(msg.t_us), msg.text)

    loop.bus.subscribe(PICTURE_TOPIC, on_picture)
    return built


def fly_rounds(arena: ArenaSpec, seeds: Sequence[int], params: Ldc2021RunParams | None = None,
               on_round: Callable[[int, dict], None] | None = None) -> list[dict]:
    """Fly several rounds (each its own world and loop); ``on_round(seed, metrics)`` after each."""
    out = []
    for s in seeds:
        _, _, metrics = build_ldc2021_round(arena, s, params).fly()
        out.append(metrics)
        if on_round is not None:
            on_round(s, metrics)
    return out

