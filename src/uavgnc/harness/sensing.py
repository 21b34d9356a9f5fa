"""The simulated sensing of a run: a vehicle's non-camera sensor suite and its rendered cameras.

``SensorRig`` bundles ``sim.sensors.SensorSuite`` (IMU, barometer, magnetometer, VO, range finders, optical
flow) with one ``CameraRenderer`` per camera of the vehicle (thesis §2.2.3: ZED/ZED2i, OpenMV) and the ZED's
stereo point cloud (Appendix C). The rig also publishes what the companion's detectors report on each camera's
frames (``SensingParams.detectors``: ArUco markers, QR codes, coloured poles on ``/<camera>/<kind>``), at the
camera's rate and with its latency, in one of two modes (``SensingParams.perception``):

* ``fast``: the geometric fast mode (``sim.virtual_detectors``), no rendering;
* ``rendered``: each camera's frame (``CameraRenderer``: the spec's resolution and lens distortion, colour only
  unless the ZED's rendered cloud is wanted) is drawn at the camera's rate and the real detectors run on it
  (``perception.MarkerDetector`` on the arena's dictionary, ``QrDetector``, ``PoleDetector``), with the markers'
  and codes' sizes of the world for their PnP poses as in the fast mode; the same message types on the same
  topics, stamped with the capture time and delivered ``latency_s`` later. ``rendered_cameras`` limits the
  rendering to some cameras (the others stay in the fast mode).

It is event driven: ``next_event_us`` says when the next sample or delivery
is due, ``step(t_us)`` returns the ``(topic, message)`` pairs delivered by then (each sensor's latency
included). Camera frames are JPEG-encoded (``CompressedImage``) so that a log stays small.
"""

from __future__ import annotations

import dataclasses
import heapq
import itertools
import math
from dataclasses import dataclass, field

import cv2
import mujoco
import numpy as np

from uavgnc.core.messages import CompressedImage, Message
from uavgnc.core.params import check_positive, unit
from uavgnc.core.vo_model import VoErrorModel
from uavgnc.perception.camera import PinholeCamera
from uavgnc.perception.markers import MarkerDetector
from uavgnc.perception.poles import PoleDetector
from uavgnc.perception.qr import QrDetector
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.camera_specs import CameraSpec, vehicle_cameras
from uavgnc.sim.cameras import CameraFrame, CameraRenderer
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.ray_depth import RayDepthCamera
from uavgnc.sim.sensors.suite import SensorSuite, vehicle_sensor_config
from uavgnc.sim.sensors.vo import LDC_BLACK_WALL
from uavgnc.sim.stereo import StereoParams, StereoPointCloud
from uavgnc.sim.virtual_detectors import VirtualMarkerDetector, VirtualPoleDetector, VirtualQrDetector, VirtualView
from uavgnc.sim.virtual_view import square_targets

#: Fast-mode detectors a rig can run on every camera (``SensingParams.detectors``).
DETECTOR_KINDS = ("markers", "qr", "poles")
#: Where the detections come from (``SensingParams.perception``).
PERCEPTION_MODES = ("fast", "rendered")
_FastDetector = VirtualMarkerDetector | VirtualQrDetector | VirtualPoleDetector
_FAST_DETECTORS = {"markers": VirtualMarkerDetector, "qr": VirtualQrDetector, "poles": VirtualPoleDetector}


def level_from_camera(view: VirtualView) -> np.ndarray:
    """``R_LC``: the camera's optical axes in its levelled optical frame L (zero roll and pitch, same azimuth),
    which the pole detector needs (§4.2.2). The companion forms it from the estimated attitude; here it comes
    from the vehicle's true attitude (EKF2's roll and pitch errors are well below a degree)."""
    view.update()
    return level_from_optical(view.pose_in_map()[1])


def level_from_optical(R_MC: np.ndarray) -> np.ndarray:
    """``R_LC`` (see ``level_from_camera``) from the optical frame's attitude ``R_MC`` in ``map``."""
    forward = R_MC[:, 2]
    psi = math.atan2(forward[1], forward[0])
    c, s = math.cos(psi), math.sin(psi)
    R_ML = np.array([[s, 0.0, c], [-c, 0.0, s], [0.0, -1.0, 0.0]])  # columns: right, down, forward
    return R_ML.T @ R_MC


_NEVER_US = 2**62


class FrameDetectors:
    """The companion's image detectors on rendered camera frames (rendered perception).

    Args:
        kinds: detector kinds (``DETECTOR_KINDS``).
        arena: the world: its marker dictionary; the sizes of its markers and QR codes give the PnP poses
            (as the fast mode's true sizes: the companion knows the 0.5 m pads and 0.19 m robot markers).
        targets_model: the MuJoCo model the square targets are read from.
    """

    def __init__(self, kinds: tuple[str, ...], arena: ArenaSpec, targets_model: mujoco.MjModel) -> None:
        targets = square_targets(targets_model, arena)
        self.kinds = kinds
        self.marker_sizes = {int(t.payload): float(t.size_m) for t in targets if t.kind == "aruco"}
        self.qr_sizes = {str(t.payload): float(t.size_m) for t in targets if t.kind == "qr"}
        self._markers = MarkerDetector(arena.aruco_dictionary) if "markers" in kinds else None
        self._qr = QrDetector() if "qr" in kinds else None
        self._poles = PoleDetector() if "poles" in kinds else None
        self._cameras: dict[str, PinholeCamera] = {}

    def detect(self, frame: CameraFrame, R_LC: np.ndarray | None = None) -> list[tuple[str, Message]]:
        """``(kind, detection)`` of every detector on ``frame``, stamped with its capture time; ``R_LC`` the
        levelled-camera rotation for the poles (``level_from_optical``)."""
        t, fid = frame.rgb.t_us, frame.rgb.frame_id
        cam = self._cameras.get(fid)
        if cam is None:  # a vehicle camera's intrinsics are fixed: one model per optical frame
            cam = self._cameras[fid] = PinholeCamera.from_camera_info(frame.info)
        out: list[tuple[str, Message]] = []
        if self._markers is not None:
            out += [("markers", d) for d in self._markers.detect(frame.rgb, cam, self.marker_sizes, t, fid)]
        if self._qr is not None:
            out += [("qr", d) for d in self._qr.detect(frame.rgb, cam, self.qr_sizes, t, fid)]
        if self._poles is not None:
            out += [("poles", d) for d in self._poles.detect(frame.rgb, cam, t, fid, R_LC)]
        return out


@dataclass
class _RigCamera:
    """One rendered camera of the rig: its renderer, whether its frames are logged, its image detectors."""

    renderer: CameraRenderer
    publish: bool
    detectors: FrameDetectors | None
    next_us: int = 0


@dataclass(frozen=True)
class SensingParams:
    """What a ``SensorRig`` simulates.

    The black wall of the LDC arena (ARENAS.md, §4.3.7) is a VO degradation zone when ``black_wall`` is set
    (None: when the arena has one, ``ArenaSpec.black_wall``).
    """

    cameras: bool = unit("", True, "render the vehicle's cameras")
    jpeg_quality: int = unit("", 85, "JPEG quality of logged frames (0-100)")
    point_cloud_rate_hz: float = unit("Hz", 2.0, "ZED point clouds per second (0: none)")
    point_cloud_stride: int = unit("px", 4, "point-cloud pixel subsampling")
    black_wall: bool | None = unit("", None, "VO degrades near the south-net black wall (None: the arena's)")
    detectors: tuple[str, ...] = unit("", (), "detections on every camera's frames: markers, qr, poles")
    perception: str = unit("", "fast", "detections from geometry (fast) or from rendered frames (rendered)")
    rendered_cameras: tuple[str, ...] | None = unit("", None, "rendered mode: the cameras rendered and detected "
                                                    "on (None: all; the others stay fast)")
    geometric_depth: bool = unit("", False, "ZED point clouds by ray casting (sim.ray_depth), not rendering")
    vo_model: VoErrorModel | None = field(default=None, metadata={
        "unit": "", "doc": "the ZED's error model (core.vo_model; None: the §3.5.3 one)"})
    vo_drift_scale: float = unit("", 1.0, "VO drift ×: the model's K, √Q_B and yaw drift (Fig. 4.21 stress)")

    @property
    def effective_vo_model(self) -> VoErrorModel:
        """The model the simulated ZED draws from: ``vo_model`` (default §3.5.3) scaled by ``vo_drift_scale``."""
        model = self.vo_model or VoErrorModel()
        return model if self.vo_drift_scale == 1.0 else model.scaled(drift=self.vo_drift_scale)

    def __post_init__(self) -> None:
        check_positive("SensingParams", point_cloud_stride=self.point_cloud_stride, vo_drift_scale=self.vo_drift_scale)
        unknown = [k for k in self.detectors if k not in DETECTOR_KINDS]
        if unknown:
            raise ValueError(f"SensingParams.detectors: unknown detector {unknown[0]!r}; choose from "
                             f"{', '.join(DETECTOR_KINDS)}")
        if self.perception not in PERCEPTION_MODES:
            raise ValueError(f"SensingParams.perception must be one of {', '.join(PERCEPTION_MODES)}, "
                             f"got {self.perception!r}")
        if not 0 <= self.jpeg_quality <= 100:
            raise ValueError(f"SensingParams.jpeg_quality must be in [0, 100], got {self.jpeg_quality!r}")
        if self.point_cloud_rate_hz < 0:
            raise ValueError(f"SensingParams.point_cloud_rate_hz must be >= 0, got {self.point_cloud_rate_hz!r}")


class SensorRig:
    """All simulated sensors of one vehicle.

    Args:
        engine: the world; sensors read its state (ground truth never leaves this class but as measurements).
        vehicle: catalogue name (``rog1`` … ``carrier1``): selects the sensor suite and the cameras.
        seed: scenario seed; the suite and the stereo noise get independent streams of it.
        params: what to simulate.
    """

    def __init__(self, engine: SimEngine, vehicle: str, seed: int, params: SensingParams | None = None) -> None:
        self.params = p = params or SensingParams()
        suite_seq, stereo_seq, detect_seq = np.random.SeedSequence(seed).spawn(3)  # first two as before
        black_wall = engine.arena.black_wall if p.black_wall is None else p.black_wall
        zones = (LDC_BLACK_WALL,) if black_wall else ()
        config = vehicle_sensor_config(vehicle, zones)
        if config.vo is not None:
            config = dataclasses.replace(config, vo=dataclasses.replace(config.vo, error=p.effective_vo_model))
        self.suite = SensorSuite(engine, config, int(suite_seq.generate_state(1)[0]))
        specs = vehicle_cameras(vehicle)
        names = [c.name for c in specs]
        rendered = set(p.rendered_cameras if p.rendered_cameras is not None else names) \
            if p.perception == "rendered" and p.detectors else set()
        unknown = sorted(rendered - set(names))
        if unknown:
            raise ValueError(f"SensingParams.rendered_cameras: vehicle {vehicle!r} has no camera {unknown[0]!r}; "
                             f"its cameras: {', '.join(names)}")
        # rendered cameras: logged frames (``cameras``) and/or the image detectors, one render per frame
        self._cams: list[_RigCamera] = []
        for spec in specs:
            if not (p.cameras or spec.name in rendered):
                continue
            wants_cloud = p.cameras and spec.name == "zed" and p.point_cloud_rate_hz > 0
            renderer = CameraRenderer(engine.model, engine.data, spec, depth=wants_cloud)
            frame_detectors = FrameDetectors(p.detectors, engine.arena, engine.model) if spec.name in rendered \
                else None
            self._cams.append(_RigCamera(renderer, p.cameras, frame_detectors))
        self.cameras: list[CameraRenderer] = [c.renderer for c in self._cams]
        #: cameras whose detections come from rendered frames, and how many frames each has detected on
        self.rendered_detection_cameras = tuple(c.name for c in specs if c.name in rendered)
        self.detected_frames = dict.fromkeys(self.rendered_detection_cameras, 0)
        self._stereo = StereoPointCloud(StereoParams(stride=p.point_cloud_stride), np.random.default_rng(stereo_seq))
        self._cloud_period_us = round(1e6 / p.point_cloud_rate_hz) if p.point_cloud_rate_hz > 0 else 0
        self._next_cloud_us = 0
        self._pending: list[tuple[int, int, str, Message]] = []
        self._seq = itertools.count()
        # fast-mode detectors: (camera spec, detectors by kind), each camera on its own frame clock; the streams
        # are drawn for every camera, so a camera in the fast mode gets the same noise whichever others render
        self._detecting: list[tuple[CameraSpec, list[tuple[str, _FastDetector]]]] = []
        if p.detectors:
            rngs = iter(np.random.default_rng(s) for s in detect_seq.spawn(len(specs) * len(p.detectors)))
            for spec in specs:
                streams = [next(rngs) for _ in p.detectors]
                if spec.name in rendered:
                    continue
                view = VirtualView(engine.model, engine.data, spec)
                kinds = [(kind, _FAST_DETECTORS[kind](view, engine.arena, rng))
                         for kind, rng in zip(p.detectors, streams, strict=True)]
                self._detecting.append((spec, kinds))
        self._next_detect_us = [0] * len(self._detecting)
        # geometric point clouds (no rendering): the ZED's rays cast into the world at the cloud rate
        self._ray_depth: RayDepthCamera | None = None
        if p.geometric_depth and self._cloud_period_us:
            zed = next((c for c in vehicle_cameras(vehicle) if c.name == "zed"), None)
            if zed is None:
                raise ValueError(f"SensingParams.geometric_depth: vehicle {vehicle!r} has no ZED camera")
            self._ray_depth = RayDepthCamera(engine.model, engine.data, zed, stereo=StereoParams(
                stride=p.point_cloud_stride), rng=np.random.default_rng(stereo_seq.spawn(1)[0]))

    @staticmethod
    def image_topic(camera: str) -> str:
        return f"/{camera}/image/compressed"

    @staticmethod
    def info_topic(camera: str) -> str:
        return f"/{camera}/camera_info"

    @staticmethod
    def detections_topic(camera: str, kind: str) -> str:
        """Topic of a camera's detections (both modes): ``/<camera>/markers``, ``/<camera>/qr``, ``/<camera>/poles``."""
        return f"/{camera}/{kind}"

    POINTS_TOPIC = "/zed/points"

    def next_event_us(self) -> int:
        """Earliest next sample or delivery [µs]."""
        t = min([self.suite.next_event_us(), *(c.next_us for c in self._cams), *self._next_detect_us,
                 self._next_cloud_us if self._ray_depth is not None else _NEVER_US])
        return min(t, self._pending[0][0]) if self._pending else t

    def step(self, t_us: int) -> list[tuple[str, Message]]:
        """Sample what is due at ``t_us`` (the engine's time) and return what is delivered by then."""
        out = self.suite.step(t_us)
        for cam in self._cams:
            if cam.next_us > t_us:
                continue
            period = cam.renderer.spec.period_us
            cam.next_us += period * ((t_us - cam.next_us) // period + 1)
            self._frame(cam, t_us)
        for i, (spec, kinds) in enumerate(self._detecting):
            if self._next_detect_us[i] > t_us:
                continue
            self._next_detect_us[i] += spec.period_us * ((t_us - self._next_detect_us[i]) // spec.period_us + 1)
            for kind, detector in kinds:
                found = detector.detect(t_us, level_from_camera(detector.view)) if isinstance(
                    detector, VirtualPoleDetector) else detector.detect(t_us)
                for detection in found:
                    self._push(t_us + spec.latency_us, self.detections_topic(spec.name, kind), detection)
        if self._ray_depth is not None and self._next_cloud_us <= t_us:
            self._next_cloud_us = t_us + self._cloud_period_us
            self._push(t_us + self._ray_depth.spec.latency_us, self.POINTS_TOPIC, self._ray_depth.measure(t_us))
        while self._pending and self._pending[0][0] <= t_us:
            _, _, topic, msg = heapq.heappop(self._pending)
            out.append((topic, msg))
        return out

    def _frame(self, cam: _RigCamera, t_us: int) -> None:
        """Render one frame; log it (JPEG, camera info, the ZED's cloud) and/or run the image detectors on it."""
        frame = cam.renderer.render(t_us)
        deliver = frame.available_us
        if cam.detectors is not None:
            self.detected_frames[cam.renderer.spec.name] += 1
            R_LC = level_from_optical(cam.renderer.pose_in_map()[1]) if "poles" in cam.detectors.kinds else None
            for kind, detection in cam.detectors.detect(frame, R_LC):
                self._push(deliver, self.detections_topic(cam.renderer.spec.name, kind), detection)
        if cam.publish:
            self._publish(frame, cam.renderer.spec.name, t_us)

    def _publish(self, frame: CameraFrame, name: str, t_us: int) -> None:
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(np.asarray(frame.rgb.data), cv2.COLOR_RGB2BGR),
                                [cv2.IMWRITE_JPEG_QUALITY, self.params.jpeg_quality])
        if not ok:
            raise RuntimeError(f"JPEG encoding of camera {name!r} failed")
        deliver = frame.available_us
        self._push(deliver, self.image_topic(name), CompressedImage(t_us, "jpeg", jpeg.tobytes(), frame.rgb.frame_id))
        self._push(deliver, self.info_topic(name), frame.info)
        if frame.depth is not None and self._cloud_period_us and self._ray_depth is None and \
                self._next_cloud_us <= t_us:  # with geometric_depth the clouds come from ray casting only
            self._next_cloud_us = t_us + self._cloud_period_us
            self._push(deliver, self.POINTS_TOPIC, self._stereo.measure(frame.depth, frame.info))

    def _push(self, deliver_us: int, topic: str, msg: Message) -> None:
        heapq.heappush(self._pending, (deliver_us, next(self._seq), topic, msg))

    def close(self) -> None:
        """Free the cameras' GL contexts."""
        for cam in self.cameras:
            cam.close()
        self.cameras.clear()
        self._cams.clear()
