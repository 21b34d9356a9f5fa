"""Readability of the intruder's reward label (LDC 2021, thesis §4.3; ARENAS.md): the geometric model the
referee and the fast mode share, and the fast mode's virtual reader.

A picture is **readable** when (ARENAS.md, issue text)

1. the whole label is inside the image: every corner of the label box and of each digit cell
   (``core.reward_label``, placed on the robot's ``robot:<name>:top`` geom) projects in front of the lens,
   inside its field of view and at least ``edge_margin_px`` inside the image (``VirtualView.project``, with
   the lens distortion of App. B), and the plate faces the camera;
2. it is unoccluded: the straight lines from the optical centre to the label's corners and digit centres
   are free of geoms (``mujoco.mj_ray``, the vehicle's own body excluded, ``VirtualView.visible``);
3. each digit is at least ``min_digit_height_px`` (12 px) tall: the distance between the projections of
   the top and bottom centres of its cell (straight above at depth Z: f_v · h / Z);
4. the motion blur is below one digit stroke: blur = the largest image displacement of a label point over
   the exposure ``T_exp`` at the current velocities (first order: a point P of the robot moving with
   ``v_R + ω_R × (P − p_R)``, seen from a camera at p_C moving with ``v_C`` and turning at ``ω_C``, has
   optical-frame velocity ``ṗ_C = R_MCᵀ (v_P − v_C) − ω_c × p_C``, ω_c = R_MCᵀ ω_C; blur = |π(p_C + ṗ_C T_exp)
   − π(p_C)|, π the distorted projection; a pure rotation ω about the optical x axis gives f ω T_exp at the
   centre), compared with the stroke width in pixels of the smallest digit (``spec.stroke_px``).

Exposure per camera (not in the thesis, assumed; ``DEFAULT_EXPOSURE_S``): the OpenMV cameras 8 ms (auto
exposure under indoor arena lighting at 30 fps), the ZED 8 ms, the PTZ 20 ms (1/50 s, a surveillance
camera's default shutter).

The fast mode's reader ``VirtualRewardReader`` turns a readable view into a ``TextReading`` with a stated
misread model (``MisreadModel``): digit i is misread with probability
``p_i = min(p_max, p_floor + (p_min_height − p_floor) exp(−(h_i − 12 px) / decay_px) + blur_gain (b / s)²)``
(h_i its height, b the blur, s the stroke width [px]) as a uniformly drawn other digit; its reported
confidence is ``1 − p_i`` when read right and ``u (1 − p_i)``, u ~ U(0, 1), when misread, so a misread digit
usually falls below the mission's retake threshold (``TextReading.confident``), as the image reader's
template margin does. Defaults are set from the image reader on synthetic labels (``perception.reward_reading``:
no digit wrong in 20 strings at 12 px, confidence ≈ 0.7 at 12 px and ≈ 0.85 from 18 px; wrong reads only
once the blur is 2–3 strokes wide).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.camera_geometry import project
from uavgnc.core.detections import TextReading
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.reward_label import DIGITS, REWARD_LABEL, RewardLabelSpec
from uavgnc.core.rotations import cross
from uavgnc.sim.actors import WorldActors
from uavgnc.sim.arena import ArenaSpec
from uavgnc.sim.markers import parse_marker
from uavgnc.sim.virtual_view import VirtualView

Array = NDArray[np.float64]

#: assumed exposure time [s] per camera name (module docstring)
DEFAULT_EXPOSURE_S = {"down": 0.008, "front": 0.008, "zed": 0.008, "ptz": 0.02}


@dataclass(frozen=True, eq=False)
class LabelTarget:
    """The label of robot ``robot``: ``text``, its marker id, the top geom ``geom_id`` and, in that geom's
    frame [m], the digit cells (n × 4 × 3, tl tr br bl) and the label box (4 × 3) on its +z face."""

    robot: str
    text: str
    marker_id: int
    geom_id: int
    digit_boxes_local: Array
    label_box_local: Array


def label_targets(model: mujoco.MjModel, arena: ArenaSpec, spec: RewardLabelSpec = REWARD_LABEL
                  ) -> tuple[LabelTarget, ...]:
    """The labels of ``arena``'s robots in ``model`` (built from it by ``sim.mjcf``)."""
    out = []
    for r in arena.robots:
        if not r.label:
            continue
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"robot:{r.name}:top")
        if gid < 0:
            raise ValueError(f"the model has no geom 'robot:{r.name}:top': build it from the same arena")
        hz = float(model.geom_size[gid, 2])
        n = len(r.label)

        def lift(xy: Array, hz: float = hz) -> Array:
            return np.concatenate((xy, np.full((*xy.shape[:-1], 1), hz)), axis=-1)

        kind, payload = parse_marker(r.marker)
        boxes, box = spec.digit_boxes_m(r.marker_size_m, n), spec.label_box_m(r.marker_size_m, n)
        out.append(LabelTarget(r.name, r.label, int(payload) if kind == "aruco" else -1, gid, lift(boxes), lift(box)))
    return tuple(out)


@dataclass(frozen=True)
class LabelViewParams:
    """Readability criteria (module docstring; ARENAS.md: at least ~12 px per digit height).

    Attributes:
        min_digit_height_px: smallest digit height of a readable picture [px].
        edge_margin_px: label corners must lie this far inside the image [px].
        occlusion_tolerance_m: a ray hit this much before a label point occludes it [m].
        blur_stroke_ratio: readable while blur < this × the stroke width [−] (1: one stroke).
    """

    min_digit_height_px: float = unit("px", 12.0, "smallest readable digit height")
    edge_margin_px: float = unit("px", 1.0, "margin inside the image border")
    occlusion_tolerance_m: float = unit("m", 0.01, "ray hit tolerance before a label point")
    blur_stroke_ratio: float = unit("", 1.0, "largest blur in strokes")

    def __post_init__(self) -> None:
        owner = "LabelViewParams"
        check_positive(owner, min_digit_height_px=self.min_digit_height_px, blur_stroke_ratio=self.blur_stroke_ratio)
        check_non_negative(owner, edge_margin_px=self.edge_margin_px, occlusion_tolerance_m=self.occlusion_tolerance_m)


@dataclass(frozen=True, eq=False)
class LabelVisibility:
    """How camera ``view`` sees a label now. ``digit_heights_px`` (n,) and ``corners_px`` (label box, 4 × 2)
    are NaN where a point is behind the lens; ``blur_px`` over the exposure, ``stroke_px`` of the smallest
    digit. ``readable`` = inside ∧ facing ∧ unoccluded ∧ tall enough ∧ blur < stroke."""

    target: LabelTarget
    inside: bool
    facing: bool
    unoccluded: bool
    digit_heights_px: Array
    stroke_px: float
    blur_px: float
    corners_px: Array
    readable: bool

    @property
    def min_digit_height_px(self) -> float:
        return float(np.min(self.digit_heights_px))

    @property
    def reason(self) -> str:
        """Why it is not readable ("" if it is): the first failed criterion."""
        if self.readable:
            return ""
        if not self.facing:
            return "seen from behind"
        if not self.inside:
            return "not wholly inside the image"
        if not self.unoccluded:
            return "occluded"
        if not self.blur_px < self.stroke_px or not math.isfinite(self.blur_px):
            return "motion blur"
        return "digits too small"


def robot_velocity(actors: WorldActors, name: str) -> Array:
    """Ground-truth velocity (3,) [m/s] in ``map`` of robot ``name`` at the last actors' update: its speed
    along its heading (``sim.actors``: constant speed, yaw = heading, turns are instantaneous)."""
    _, yaw = actors.robot_pose(name)
    v = actors.robots[name].spec.speed_m_s
    return np.array([v * math.cos(yaw), v * math.sin(yaw), 0.0])


class LabelView:
    """The readability model of the labels of ``arena`` for one camera.

    Args:
        view: the camera (optics, ground-truth pose, ray casts; ``sim.virtual_view``).
        arena: the world (its robots' labels).
        params: readability criteria.
        spec: font and layout of the labels.
        exposure_s: exposure time [s] (default ``DEFAULT_EXPOSURE_S`` of the camera's name, else 8 ms).
    """

    def __init__(self, view: VirtualView, arena: ArenaSpec, params: LabelViewParams | None = None,
                 spec: RewardLabelSpec = REWARD_LABEL, exposure_s: float | None = None) -> None:
        self.view, self.arena, self.spec = view, arena, spec
        self.params = params or LabelViewParams()
        self.exposure_s = DEFAULT_EXPOSURE_S.get(view.spec.name, 0.008) if exposure_s is None else exposure_s
        check_non_negative("LabelView", exposure_s=self.exposure_s)
        self.targets = label_targets(view.model, arena, spec)
        self._vel = np.zeros(6)

    def target(self, robot: str) -> LabelTarget:
        for t in self.targets:
            if t.robot == robot:
                return t
        raise KeyError(f"robot {robot!r} has no label; labelled robots: {', '.join(t.robot for t in self.targets)}")

    def camera_twist(self) -> tuple[Array, Array]:
        """(linear velocity [m/s] of the optical centre, angular velocity [rad/s]) in ``map``, from MuJoCo's
        state of the carrying body (``mj_objectVelocity`` of its frame, shifted to the lens)."""
        m, d, v = self.view.model, self.view.data, self.view
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_comVel(m, d)
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_XBODY, v.body_id, self._vel, 0)
        w, v_b = self._vel[:3].copy(), self._vel[3:].copy()
        p_C, _ = v.pose_in_map()
        return v_b + cross(w, p_C - np.asarray(d.xpos[v.body_id])), w

    def assess(self, target: LabelTarget | str, *, camera_velocity: tuple[ArrayLike, ArrayLike] | None = None,
               target_velocity: ArrayLike = (0.0, 0.0, 0.0),
               target_angular_velocity: ArrayLike = (0.0, 0.0, 0.0)) -> LabelVisibility:
        """Readability of ``target`` (or robot name) now.

        Args:
            camera_velocity: (v_C [m/s], ω_C [rad/s]) of the camera in ``map`` (default ``camera_twist()``).
            target_velocity, target_angular_velocity: of the robot's body in ``map`` [m/s, rad/s]
                (``robot_velocity``; mocap bodies have no velocity in MuJoCo).
        """
        t = self.target(target) if isinstance(target, str) else target
        v, p = self.view, self.params
        v.update()
        p_MC, R_MC = v.pose_in_map()
        v_C, w_C = self.camera_twist() if camera_velocity is None else (np.asarray(a, dtype=float)
                                                                         for a in camera_velocity)
        R_MG = np.asarray(v.data.geom_xmat[t.geom_id]).reshape(3, 3)
        p_MG = np.asarray(v.data.geom_xpos[t.geom_id])
        boxes_M = p_MG + t.digit_boxes_local.reshape(-1, 3) @ R_MG.T
        label_M = p_MG + t.label_box_local @ R_MG.T
        facing = float(R_MG[:, 2] @ (p_MC - label_M.mean(axis=0))) > 0.0
        pts = np.vstack((label_M, boxes_M))
        uv, ok = v.project(pts, p_MC, R_MC)
        m = p.edge_margin_px
        inside = bool(ok.all() and uv[:, 0].min() >= m - 0.5 and uv[:, 1].min() >= m - 0.5
                      and uv[:, 0].max() <= v.width - 0.5 - m and uv[:, 1].max() <= v.height - 0.5 - m)
        front = (pts - p_MC) @ R_MC[:, 2] > 1e-6
        uv = np.where(front[:, None], uv, np.nan)
        cells = uv[4:].reshape(-1, 4, 2)
        heights = np.linalg.norm(0.5 * (cells[:, 2] + cells[:, 3]) - 0.5 * (cells[:, 0] + cells[:, 1]), axis=1)
        stroke = self.spec.stroke_px(float(np.min(heights))) if np.all(np.isfinite(heights)) else math.nan
        blur = self._blur_px(pts, front, p_MC, R_MC, v_C, w_C, p_MG, np.asarray(target_velocity, dtype=float),
                             np.asarray(target_angular_velocity, dtype=float))
        unoccluded = False
        if facing and inside:
            centres = boxes_M.reshape(-1, 4, 3).mean(axis=1)
            unoccluded = bool(v.visible(np.vstack((label_M, centres)), p_MC, p.occlusion_tolerance_m).all())
        readable = bool(facing and inside and unoccluded and np.min(heights) >= p.min_digit_height_px
                        and blur < p.blur_stroke_ratio * stroke)
        return LabelVisibility(t, inside, facing, unoccluded, heights, stroke, blur, uv[:4], readable)

    def _blur_px(self, pts: Array, front: NDArray[np.bool_], p_MC: Array, R_MC: Array, v_C: Array, w_C: Array,
                 p_R: Array, v_R: Array, w_R: Array) -> float:
        """Largest image displacement [px] of the points in front of the lens over the exposure (first
        order, module docstring)."""
        q = pts[front]
        if not len(q):
            return math.nan
        pc = (q - p_MC) @ R_MC
        v_P = v_R + cross(w_R, q - p_R)
        dp = (v_P - v_C) @ R_MC - cross(R_MC.T @ w_C, pc)
        moved = pc + dp * self.exposure_s
        if np.any(moved[:, 2] <= 1e-6):
            return math.inf
        a, b = project(self.view.K, self.view.D, pc), project(self.view.K, self.view.D, moved)
        return float(np.max(np.linalg.norm(b - a, axis=1)))


@dataclass(frozen=True)
class MisreadModel:
    """Per-digit misread probability of the fast mode's reader (module docstring; assumed, set from the
    image reader's behaviour on synthetic labels).

    Attributes:
        p_floor: misread probability of a large, sharp digit [−].
        p_min_height: misread probability at the 12 px readability limit [−].
        decay_px: height over which the excess probability falls by e [px].
        blur_gain: added probability per (blur / stroke)² [−].
        p_max: upper bound [−].
    """

    p_floor: float = unit("", 0.001, "misread probability of large sharp digits")
    p_min_height: float = unit("", 0.02, "misread probability at 12 px")
    decay_px: float = unit("px", 4.0, "decay of the height term")
    blur_gain: float = unit("", 0.1, "added probability per (blur/stroke)^2")
    p_max: float = unit("", 0.9, "upper bound")

    def __post_init__(self) -> None:
        check_positive("MisreadModel", decay_px=self.decay_px)
        check_non_negative("MisreadModel", p_floor=self.p_floor, p_min_height=self.p_min_height,
                           blur_gain=self.blur_gain)
        if not 0.0 <= self.p_floor <= self.p_max <= 1.0:
            raise ValueError(f"MisreadModel: need 0 <= p_floor <= p_max <= 1, got {self.p_floor!r}, {self.p_max!r}")

    def p_error(self, height_px: ArrayLike, blur_px: float, stroke_px: float) -> Array:
        """Misread probability of digits ``height_px`` tall under ``blur_px`` of blur with strokes
        ``stroke_px`` wide."""
        h = np.asarray(height_px, dtype=float)
        excess = (self.p_min_height - self.p_floor) * np.exp(-(h - 12.0) / self.decay_px)
        p = self.p_floor + np.maximum(excess, 0.0) + self.blur_gain * (blur_px / stroke_px) ** 2
        return np.clip(p, 0.0, self.p_max)


class VirtualRewardReader:
    """Fast mode of ``perception.RewardReader``: a ``TextReading`` of every readable label (module
    docstring), its digits misread per ``model``.

    Args:
        label_view: the camera's readability model.
        rng: draws the misreads and the confidences of misread digits.
        model: the misread model.
    """

    def __init__(self, label_view: LabelView, rng: np.random.Generator, model: MisreadModel | None = None) -> None:
        self.label_view, self.rng, self.model = label_view, rng, model or MisreadModel()

    def read(self, t_us: int, target: LabelTarget | str | None = None, *,
             camera_velocity: tuple[ArrayLike, ArrayLike] | None = None,
             target_velocity: ArrayLike = (0.0, 0.0, 0.0), target_angular_velocity: ArrayLike = (0.0, 0.0, 0.0),
             frame_id: str | None = None) -> TextReading | None:
        """The reading at capture time ``t_us`` [µs] of ``target`` (default the world's only label), or None
        when the label is not readable. Velocities as ``LabelView.assess``."""
        lv = self.label_view
        if target is None:
            if len(lv.targets) != 1:
                raise ValueError(f"name the target: the world has {len(lv.targets)} labels")
            target = lv.targets[0]
        s = lv.assess(target, camera_velocity=camera_velocity, target_velocity=target_velocity,
                      target_angular_velocity=target_angular_velocity)
        if not s.readable:
            return None
        p = self.model.p_error(s.digit_heights_px, s.blur_px, s.stroke_px)
        text, conf = [], []
        for ch, p_i in zip(s.target.text, p, strict=True):
            if self.rng.random() < p_i:
                others = [d for d in DIGITS if d != ch]
                text.append(others[int(self.rng.integers(len(others)))])
                conf.append(float(self.rng.random()) * (1.0 - p_i))
            else:
                text.append(ch)
                conf.append(1.0 - float(p_i))
        return TextReading(t_us, "".join(text), np.array(conf), s.min_digit_height_px, s.target.marker_id,
                           frame_id or lv.view.spec.frame_id, s.corners_px)


__all__ = ["DEFAULT_EXPOSURE_S", "LabelTarget", "LabelView", "LabelViewParams", "LabelVisibility", "MisreadModel",
           "VirtualRewardReader", "label_targets", "robot_velocity"]
