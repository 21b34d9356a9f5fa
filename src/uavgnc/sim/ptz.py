"""The fixed pan-tilt-zoom ground camera (ARENAS.md; thesis §4.3–4.4: teleoperated by the ground station).

``PtzCamera`` points the mocap body ``ptz`` (``sim.world_content``) and zooms by scaling the focal lengths
of the MuJoCo camera ``ptz`` in ``model.cam_intrinsic``; render it with ``CameraRenderer(model, data,
ptz.camera_spec, camera="ptz", configure=False)`` (or ``ptz.renderer()``), whose ``CameraInfo`` then
carries the zoomed K.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from uavgnc.core.camera_geometry import mount_rotation
from uavgnc.core.rotations import rotmat_to_quat
from uavgnc.sim.camera_specs import PIXEL_PITCH_M, CameraSpec
from uavgnc.sim.cameras import CameraRenderer
from uavgnc.sim.content import PtzSpec
from uavgnc.sim.virtual_view import VirtualView
from uavgnc.sim.world_content import ptz_camera_spec


class PtzCamera:
    """Pan [rad] (ENU azimuth of the optical axis, 0 = east, + counter-clockwise; clipped to
    ``spec.pan_home_rad ± spec.pan_range_rad``), tilt [rad] below the horizontal (clipped to the spec's limits)
    and zoom factor (clipped to [1, ``spec.max_zoom``]).

    Args:
        model, data: a world built with ``spec`` (``ArenaSpec.ptz``).
        spec: the PTZ description.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, spec: PtzSpec) -> None:
        self.model, self.data, self.spec = model, data, spec
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "ptz")
        self._cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "ptz")
        if body < 0 or self._cam < 0 or model.body_mocapid[body] < 0:
            raise ValueError("the model has no PTZ camera: build it from an arena with a ptz entry")
        self._mocap = int(model.body_mocapid[body])
        self.camera_spec: CameraSpec = ptz_camera_spec(spec)
        self._focal0 = np.diag(self.camera_spec.K)[:2] * PIXEL_PITCH_M
        self.pan_rad, self.tilt_rad, self.zoom = spec.pan_rad, spec.tilt_rad, 1.0
        self.point(spec.pan_rad, spec.tilt_rad, 1.0)

    def point(self, pan_rad: float, tilt_rad: float, zoom: float | None = None) -> None:
        """Turn to ``pan_rad``/``tilt_rad`` and, if given, set the zoom (takes effect at the next render)."""
        if not all(math.isfinite(v) for v in (pan_rad, tilt_rad, 1.0 if zoom is None else zoom)):
            raise ValueError(f"PTZ set-points must be finite, got {pan_rad!r}, {tilt_rad!r}, {zoom!r}")
        s = self.spec
        off = math.remainder(pan_rad - s.pan_home_rad, 2 * math.pi)
        self.pan_rad = math.remainder(s.pan_home_rad + min(max(off, -s.pan_range_rad), s.pan_range_rad), 2 * math.pi)
        self.tilt_rad = min(max(tilt_rad, s.tilt_min_rad), s.tilt_max_rad)
        self.data.mocap_quat[self._mocap] = rotmat_to_quat(mount_rotation(self.pan_rad, self.tilt_rad))
        if zoom is not None:
            self.zoom = min(max(float(zoom), 1.0), self.spec.max_zoom)
            self.model.cam_intrinsic[self._cam, :2] = self._focal0 * self.zoom

    def renderer(self, **kwargs: object) -> CameraRenderer:
        """A ``CameraRenderer`` of the PTZ that keeps the zoom set here (``configure=False``)."""
        return CameraRenderer(self.model, self.data, self.camera_spec, "ptz", configure=False, **kwargs)  # type: ignore[arg-type]

    @property
    def fov_rad(self) -> tuple[float, float]:
        """Current (horizontal, vertical) field of view [rad]."""
        h, v = self.spec.hfov_rad, self.spec.vfov_rad
        return (2 * math.atan(math.tan(h / 2) / self.zoom), 2 * math.atan(math.tan(v / 2) / self.zoom))

    @property
    def R_MC(self) -> NDArray[np.float64]:
        """Orientation of the optical frame in ``map``."""
        return mount_rotation(self.pan_rad, self.tilt_rad)

    @property
    def position_m(self) -> NDArray[np.float64]:
        return np.array(self.spec.position_m)


class PtzVirtualView(VirtualView):
    """The PTZ as a camera of the geometric fast mode (``sim.virtual_view``) at one zoom: its optics at that
    zoom, its pose from ``ptz``'s current pan and tilt; ray casts exclude the PTZ body."""

    def __init__(self, ptz: PtzCamera, zoom: float) -> None:
        s = ptz.spec
        h = 2 * math.atan(math.tan(s.hfov_rad / 2) / zoom)
        v = 2 * math.atan(math.tan(s.vfov_rad / 2) / zoom)
        super().__init__(ptz.model, ptz.data, dataclasses.replace(ptz.camera_spec, hfov_rad=h, vfov_rad=v),
                         body="ptz", sync_kinematics=False)
        self.ptz = ptz

    def pose_in_map(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        return self.ptz.position_m, self.ptz.R_MC
