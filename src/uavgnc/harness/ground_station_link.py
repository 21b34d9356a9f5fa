"""Plumbing of the LDC ground station (``mission.ground_station``): the simulated PTZ it points, the marker
detector on its frames, and the radio link that carries its sightings to the companion.

At the PTZ frame rate the node points the PTZ where the ground station's schedule says, takes a frame —
geometric fast mode (``sim.ptz.PtzVirtualView`` + ``sim.virtual_detectors.VirtualMarkerDetector``, one
detector per zoom used) or rendered (MuJoCo frame + ``perception.MarkerDetector``) — and hands the detections
to the ground station ``ptz.latency_s`` after capture; the ground station's sightings reach the bus topic
``SIGHTINGS_TOPIC`` ``link_latency_s`` later (ARENAS.md: 0.2 s from image to the companion in all), with the
frame's pointing on ``PTZ_FRAMES_TOPIC`` (the companion discounts what a frame without robots saw).
"""

from __future__ import annotations

import heapq
import itertools

import numpy as np

from uavgnc.core.bus import TopicBus
from uavgnc.core.clock import seconds_to_us
from uavgnc.core.detections import MarkerDetection
from uavgnc.core.mission_messages import PtzCommand
from uavgnc.mission.ground_station import GroundStation, PtzBriefing
from uavgnc.perception.camera import PinholeCamera
from uavgnc.perception.markers import MarkerDetector
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.ptz import PtzCamera, PtzVirtualView
from uavgnc.sim.virtual_detectors import VirtualMarkerDetector
from uavgnc.sim.virtual_view import square_targets

SIGHTINGS_TOPIC = "/ground_station/sightings"
PTZ_FRAMES_TOPIC = "/ground_station/ptz_frames"
PTZ_COMMAND_TOPIC = "/ground_station/ptz_command"
PTZ_MARKERS_TOPIC = "/ptz/markers"


def ptz_briefing(engine: SimEngine) -> PtzBriefing:
    """What the team is told of the arena's PTZ (its spec: pose, optics, limits)."""
    s = engine.arena.ptz
    if s is None:
        raise ValueError(f"arena {engine.arena.name!r} has no PTZ camera")
    ptz = PtzCamera(engine.model, engine.data, s)
    return PtzBriefing(tuple(float(v) for v in s.position_m), s.hfov_rad, s.vfov_rad, ptz.camera_spec.width_px,
                       s.max_zoom, s.rate_hz, s.pan_home_rad, s.pan_range_rad, s.tilt_min_rad, s.tilt_max_rad)


class GroundStationNode:
    """The PTZ, its detector and the link (see the module docstring); ``step`` runs at the PTZ frame rate.

    Args:
        engine: the world with a PTZ.
        station: the ground station program.
        bus: where the sightings (and the PTZ commands, for the log) are published.
        rng: the fast-mode detector's noise.
        rendered: detect on rendered frames instead of the fast mode.
        link_latency_s: radio link from the ground station to the companion [s].
    """

    def __init__(self, engine: SimEngine, station: GroundStation, bus: TopicBus, rng: np.random.Generator,
                 rendered: bool = False, link_latency_s: float = 0.1) -> None:
        if engine.arena.ptz is None:
            raise ValueError(f"arena {engine.arena.name!r} has no PTZ camera")
        self.engine, self.station, self.bus, self.rng = engine, station, bus, rng
        self.ptz = PtzCamera(engine.model, engine.data, engine.arena.ptz)
        self.rendered = rendered
        self._targets = square_targets(engine.model, engine.arena)
        self._detectors: dict[float, VirtualMarkerDetector] = {}
        self._renderer = self.ptz.renderer() if rendered else None
        self._image_detector = MarkerDetector(engine.arena.aruco_dictionary) if rendered else None
        self._camera_latency_us = seconds_to_us(engine.arena.ptz.latency_s)
        self._link_latency_us = seconds_to_us(link_latency_s)
        self._pending: list[tuple[int, int, str, object]] = []
        self._seq = itertools.count()
        self.frames = 0
        self.detections = 0

    def _fast(self, t_us: int, zoom: float) -> list[MarkerDetection]:
        key = round(zoom, 2)
        det = self._detectors.get(key)
        if det is None:
            det = VirtualMarkerDetector(PtzVirtualView(self.ptz, key), self.engine.arena, self.rng,
                                        targets=self._targets)
            self._detectors[key] = det
        return det.detect(t_us, frame_id="ptz_optical")

    def _from_image(self, t_us: int) -> list[MarkerDetection]:
        assert self._renderer is not None and self._image_detector is not None
        frame = self._renderer.render(t_us)
        camera = PinholeCamera.from_camera_info(frame.info)
        sizes = {int(t.payload): t.size_m for t in self._targets if t.kind == "aruco"}
        return self._image_detector.detect(np.asarray(frame.rgb.data), camera, sizes, t_us, "ptz_optical")

    def step(self, t_us: int) -> None:
        while self._pending and self._pending[0][0] <= t_us:
            _, _, kind, payload = heapq.heappop(self._pending)
            if kind == "frame":
                detections, pointing = payload  # type: ignore[misc]
                arrive = t_us + self._link_latency_us
                for s in self.station.sightings(detections, pointing):
                    heapq.heappush(self._pending, (arrive, next(self._seq), SIGHTINGS_TOPIC, s))
                heapq.heappush(self._pending, (arrive, next(self._seq), PTZ_FRAMES_TOPIC, pointing))
            else:
                self.bus.publish(kind, payload)  # type: ignore[arg-type]
        cmd = self.station.pointing(t_us)
        self.ptz.point(cmd.pan_rad, cmd.tilt_rad, cmd.zoom)
        actual = PtzCommand(t_us, self.ptz.pan_rad, self.ptz.tilt_rad, self.ptz.zoom)
        self.bus.publish(PTZ_COMMAND_TOPIC, actual)
        found = self._from_image(t_us) if self.rendered else self._fast(t_us, actual.zoom)
        self.frames += 1
        self.detections += len(found)
        for d in found:
            self.bus.publish(PTZ_MARKERS_TOPIC, d)
        heapq.heappush(self._pending, (t_us + self._camera_latency_us, next(self._seq), "frame", (found, actual)))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

