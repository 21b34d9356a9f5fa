"""Plumbing of the reward pictures (LDC 2021): the down camera's frames of the intruder's label, read on board
and judged by the referee.

At the camera's frame rate the node assesses the label with the readability model (``sim.label_view``: inside,
unoccluded, ≥ 12 px digits, blur below a stroke) — the referee's ground truth, kept per capture time for
``readable_at`` — and delivers to the companion, the camera's latency later on ``READING_TOPIC``, what the
on-board reader makes of the frame: in fast mode the ``VirtualRewardReader`` (its misread model) on readable
views, in rendered mode ``perception.RewardReader`` on the MuJoCo frame whenever the label is in view.
"""

from __future__ import annotations

import heapq
import itertools

import numpy as np

from uavgnc.core.bus import TopicBus
from uavgnc.core.clock import seconds_to_us
from uavgnc.perception.reward_reading import RewardReader
from uavgnc.sim.actors import WorldActors
from uavgnc.sim.camera_specs import CameraSpec
from uavgnc.sim.cameras import CameraRenderer
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.label_view import LabelView, VirtualRewardReader, robot_velocity
from uavgnc.sim.virtual_view import VirtualView

READING_TOPIC = "/down/reward"


class RewardCameraNode:
    """The down camera's reward pictures (see the module docstring); ``step`` at the camera's rate.

    Args:
        engine: the world; its one labelled robot is the intruder.
        camera: the down camera's spec.
        actors: the moving robots (their velocities enter the blur).
        bus: where the readings are published.
        rng: the fast-mode misreads.
        rendered: read rendered frames with the image reader instead.
        keep_s: how long the readability verdicts are kept [s].
    """

    def __init__(self, engine: SimEngine, camera: CameraSpec, actors: WorldActors | None, bus: TopicBus,
                 rng: np.random.Generator, rendered: bool = False, keep_s: float = 30.0) -> None:
        self.view = LabelView(VirtualView(engine.model, engine.data, camera), engine.arena)
        self.reader = VirtualRewardReader(self.view, rng)
        self.camera, self.actors, self.bus, self.rendered = camera, actors, bus, rendered
        self.targets = self.view.targets
        self._renderer = CameraRenderer(engine.model, engine.data, camera) if rendered and self.targets else None
        self._image_reader = RewardReader() if rendered else None
        self._latency_us = seconds_to_us(camera.latency_s)
        self._keep_us = seconds_to_us(keep_s)
        self._verdicts: dict[int, bool] = {}
        self._pending: list[tuple[int, int, object]] = []
        self._seq = itertools.count()
        self.readable_frames = 0
        self.readings = 0

    def readable_at(self, t_us: int) -> bool:
        """The referee's verdict on the frame captured at ``t_us`` (False if unknown)."""
        return self._verdicts.get(int(t_us), False)

    def step(self, t_us: int) -> None:
        while self._pending and self._pending[0][0] <= t_us:
            _, _, msg = heapq.heappop(self._pending)
            self.bus.publish(READING_TOPIC, msg)  # type: ignore[arg-type]
        if not self.targets:
            return
        target = self.targets[0]
        v_R = robot_velocity(self.actors, target.robot) if self.actors is not None else np.zeros(3)
        seen = self.view.assess(target, target_velocity=v_R)
        self._verdicts[t_us] = seen.readable
        cutoff = t_us - self._keep_us  # verdicts are inserted in time order: the oldest is the first key
        while (oldest := next(iter(self._verdicts))) < cutoff:
            del self._verdicts[oldest]
        reading = None
        if self.rendered:
            if seen.inside and seen.facing and self._renderer is not None and self._image_reader is not None:
                frame = self._renderer.render(t_us)
                reading = self._image_reader.read(frame.rgb, t_us, K=frame.info.K, D=frame.info.D,
                                                  frame_id=self.camera.frame_id)  # rgb8: greyed as RGB
        elif seen.readable:
            reading = self.reader.read(t_us, target, target_velocity=v_R, frame_id=self.camera.frame_id)
        self.readable_frames += int(seen.readable)
        if reading is not None and reading.text:
            self.readings += 1
            heapq.heappush(self._pending, (t_us + self._latency_us, next(self._seq), reading))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
