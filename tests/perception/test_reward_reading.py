"""GIVEN pictures of a 10-digit reward label WHEN read by perception.RewardReader THEN every digit is right
with a high confidence from ~14 px digits, and the reading is refused (not confident) when the digits are too
small or blurred over several strokes; a rendered LDC 2021 frame of the intruder reads its label.

The synthetic labels are drawn here with ``cv2.putText`` (not the simulator's drawing): a whole string (one
row) or two rows of five, grey on light grey, warped by a random perspective and rotation, blurred, noisy."""

from __future__ import annotations

import math
import os

import cv2
import numpy as np
import pytest

from uavgnc.perception.reward_reading import RewardReader

os.environ.setdefault("MUJOCO_GL", "egl")

READER = RewardReader()


def synthetic_label(text: str, digit_px: float, rng: np.random.Generator, *, rows: int = 1, angle_deg: float = 0.0,
                    perspective: float = 0.1, noise: float = 4.0, motion_blur_px: float = 0.0,
                    size: tuple[int, int] = (480, 640)) -> np.ndarray:
    """A grey image of ``text`` on a light label, digits ≈ ``digit_px`` tall, over a dark background."""
    s = 8  # draw 8× larger, then warp down with area averaging
    big_h = digit_px * s
    scale = cv2.getFontScaleFromHeight(cv2.FONT_HERSHEY_SIMPLEX, 100) * big_h / 100 * 1.0
    probe = np.zeros((400, 400), np.uint8)
    cv2.putText(probe, "8", (50, 300), cv2.FONT_HERSHEY_SIMPLEX, scale, 255, 1, cv2.LINE_AA)
    ink = np.flatnonzero((probe > 127).any(axis=1))
    scale *= big_h / (ink[-1] - ink[0] + 1)  # ink of the digits ``big_h`` tall
    lines = [text] if rows == 1 else [text[:5], text[5:]]
    (tw, _), _ = cv2.getTextSize(lines[0], cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    W, H = int(tw + 0.6 * big_h), int(len(lines) * 1.4 * big_h + 0.4 * big_h)
    label = np.full((H, W), 235, np.uint8)
    for i, line in enumerate(lines):
        org = (int(0.3 * big_h), int(0.3 * big_h + big_h + i * 1.4 * big_h))
        cv2.putText(label, line, org, cv2.FONT_HERSHEY_SIMPLEX, scale, 20, 1, cv2.LINE_AA)
    h_out, w_out = size
    a = math.radians(angle_deg)
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    half = np.array([[-W, -H], [W, -H], [W, H], [-W, H]]) / (2 * s)
    jitter = rng.uniform(-perspective, perspective, (4, 2)) * 0.3 * min(W, H) / s
    dst = (half * (1 + rng.uniform(-perspective, perspective, (4, 1))) + jitter) @ R.T
    dst += np.array([w_out / 2, h_out / 2]) + rng.uniform(-20, 20, 2)
    M = cv2.getPerspectiveTransform(np.array([[0, 0], [W, 0], [W, H], [0, H]], np.float32), dst.astype(np.float32))
    out = np.full((h_out, w_out), 60, np.uint8)
    cv2.warpPerspective(cv2.GaussianBlur(label, (0, 0), 0.4 * s), M, (w_out, h_out), dst=out, flags=cv2.INTER_AREA,
                        borderMode=cv2.BORDER_TRANSPARENT)
    img = out.astype(float)
    if motion_blur_px > 0:  # a horizontal box kernel of that length
        n = math.ceil(motion_blur_px) | 1
        k = np.zeros((n, n))
        k[n // 2, :] = 1.0
        img = cv2.filter2D(img, -1, k / k.sum())
    img += rng.normal(0.0, noise, img.shape)
    return np.clip(img, 0, 255).astype(np.uint8)


def _strings(rng: np.random.Generator, n: int) -> list[str]:
    return ["".join(rng.choice(list("0123456789"), 10)) for _ in range(n)]


@pytest.mark.parametrize("digit_px", [14, 20, 32])
@pytest.mark.parametrize("rows", [1, 2])
def test_reads_every_digit_above_14_px(digit_px, rows):
    rng = np.random.default_rng(100 + digit_px + rows)
    for text in _strings(rng, 4):
        img = synthetic_label(text, digit_px, rng, rows=rows, angle_deg=rng.uniform(-180, 180))
        r = READER.read(img, 7)
        assert r is not None and r.text == text, (text, r)
        assert r.confident(0.5) and r.t_us == 7 and r.marker_id == -1
        assert r.min_digit_height_px == pytest.approx(digit_px, rel=0.2)


def test_too_small_digits_are_refused():
    rng = np.random.default_rng(3)
    for text in _strings(rng, 4):
        r = READER.read(synthetic_label(text, 6.5, rng, rows=2, angle_deg=rng.uniform(-20, 20)))
        assert r is None or not r.confident(0.5)


def test_blur_over_three_strokes_gives_low_confidence_never_a_confident_misread():
    rng = np.random.default_rng(4)
    stroke_px = 20 * 0.133  # regular sans, 20 px digits
    sharp, blurred = [], []
    for text in _strings(rng, 5):
        for blur, out in ((0.0, sharp), (3.2 * stroke_px, blurred)):
            r = READER.read(synthetic_label(text, 20, rng, rows=2, motion_blur_px=blur))
            out.append(r is not None and r.confident(0.5))
            assert r is None or not r.confident(0.5) or r.text == text
    assert all(sharp) and not any(blurred)


def test_rendered_intruder_label_reads_from_1_m():
    from uavgnc.io.arena_yaml import load_arena
    from uavgnc.perception.markers import MarkerDetector
    from uavgnc.sim.actors import WorldActors
    from uavgnc.sim.camera_specs import vehicle_cameras
    from uavgnc.sim.cameras import CameraRenderer
    from uavgnc.sim.engine import SimEngine
    from uavgnc.sim.vehicles import vehicle_spec

    arena = load_arena("ldc2021")
    label = next(r.label for r in arena.robots if r.name == "c")
    e = SimEngine(arena, vehicle_spec("rog2"))
    actors = WorldActors(e.model, e.data, arena, np.random.default_rng(3))
    cam = next(c for c in vehicle_cameras("rog2") if c.name == "down").with_(resolution="VGA")
    xy, _ = actors.robot_pose("c")
    e.reset(xy - np.array(cam.position_m[:2]), yaw_rad=0.4, z_m=1.1)  # the lens ~1 m above the plate
    actors.update(0)
    with CameraRenderer(e.model, e.data, cam) as renderer:
        frame = renderer.render(5)
    (marker,) = [d for d in MarkerDetector().detect(frame.rgb) if d.marker_id == 23]
    with_marker = READER.read(frame.rgb, frame.rgb.t_us, marker=marker, K=frame.info.K, D=frame.info.D)
    without = READER.read(frame.rgb, frame.rgb.t_us)
    for r in (with_marker, without):
        assert r is not None and r.text == label and r.confident(0.5)
    assert with_marker.marker_id == 23 and with_marker.t_us == 5
    assert 15 < with_marker.min_digit_height_px < 25  # f_v · 0.04 / ~1 m at VGA (f_v ≈ 450 px)


def test_text_reading_logs_to_mcap(tmp_path):
    from uavgnc.core.detections import TextReading
    from uavgnc.io.mcap_log import McapLogger, read_mcap

    corners = np.array([[10.0, 20.0], [60.0, 21.0], [59.0, 40.0], [11.0, 39.5]])
    msg = TextReading(2_000_250, "5273918406", np.linspace(0.5, 0.95, 10), 16.25, 23, "down_optical_frame", corners)
    with McapLogger(tmp_path / "t.mcap") as log:
        log.record("/reward", msg)
    ((_, datatype, _, m),) = read_mcap(tmp_path / "t.mcap")
    assert datatype == "uavgnc_msgs/msg/TextReading" and m.header.frame_id == "down_optical_frame"
    assert (m.text, m.min_digit_height, m.marker_id) == ("5273918406", 16.25, 23)
    assert list(m.confidence) == list(np.linspace(0.5, 0.95, 10)) and list(m.corners) == list(corners.ravel())
