"""Reading the intruder robot's reward string from a picture (LDC 2021, thesis §4.3: "a readable picture of
the reward string"; the thesis left the reading to the operator, here it is done on board).

The label's font and layout are ``core.reward_label.RewardLabelSpec`` (4 cm black digits of OpenCV's
``FONT_HERSHEY_SIMPLEX`` under the robot's ArUco marker). ``RewardReader.read`` works in four steps:

1. **Rectify** the label into a fronto-parallel grey canvas. With the robot's ``MarkerDetection`` the plate
   is a known plane: the homography from the marker's four corners (in plate coordinates, undistorted
   through the camera's K, D when given, eq. B.22–B.25) maps the spec's label box onto the image, and the
   canvas is resampled through it (``cv2.remap``), upright. Without a marker the label is the largest
   bright convex quadrilateral of the image (Otsu threshold, external contours, ``cv2.approxPolyDP``; the
   three largest are tried, a pad may be larger), warped by ``cv2.getPerspectiveTransform``; its up
   direction is unknown, so the four 90° turns are read and the reading with the highest total confidence
   is kept (a 180° turn of 0, 1, 8 reads the same and 6 ↔ 9
   swap: a string of only those digits is ambiguous without the marker).
2. **Segment** the digits: Otsu threshold of the canvas (ink dark), 8-connected components, the cluster of
   components of a common height (the largest set within ±20 % of one height, which drops the marker,
   specks and the plate's border), grouped into rows by their centre heights, each row read left to right.
3. **Classify** each component against templates of the ten digits drawn by ``cv2.putText`` in the spec's
   font (ink cropped and scaled to a common height keeping the aspect ratio, grey levels, lightly blurred):
   normalised cross-correlation (``cv2.matchTemplate``, ``TM_CCOEFF_NORMED``) over ±``search_px`` shifts.
4. **Confidence** per digit: ``clip((s1 − s_floor) / (1 − s_floor)) · clip((s1 − s2) / margin_full)`` from
   the best score s1 and the best score of another digit s2 (both in [−1, 1]); a digit less than
   ``min_digit_height_px`` tall in the image gets 0 (too few pixels to trust). ``TextReading.confident``
   tells the mission whether to retake the picture.

Measured on synthetic labels (``tests/perception/test_reward_reading.py``: ``cv2.putText`` strings under random
perspective, rotation, noise and blur): all ten digits right from ~12 px digit height; at 7 px or under a
blur wider than a stroke the confidence falls below 0.5.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.camera_geometry import project, undistort_normalized
from uavgnc.core.detections import MarkerDetection, TextReading
from uavgnc.core.params import check_non_negative, check_positive, unit
from uavgnc.core.reward_label import DIGITS, REWARD_LABEL, RewardLabelSpec
from uavgnc.perception.images import ImageLike, to_gray

Array = NDArray[np.float64]
Grey = NDArray[np.uint8]
PointMap = Callable[[Array], Array]  # canvas pixels (n × 2) → image pixels (n × 2)

_TEMPLATE_H = 32  # template and query height [px]
_TEMPLATE_W = 28  # template canvas width [px] (widest digit ≈ 0.78 h)
_TEMPLATE_BLUR_SIGMA = 0.8  # [px] at the template height


@dataclass(frozen=True)
class RewardReaderParams:
    """Settings of ``RewardReader`` (module docstring).

    Attributes:
        n_digits: length of the reward string (ARENAS.md: 10).
        marker_size_m: side of the robot's marker [m] (§4.3: 0.19), to place the label from its corners.
        canvas_digit_px: digit height in the rectified canvas of the marker path [px].
        quad_upsample: canvas size over the label quadrilateral's size in the image (no-marker path).
        min_digit_height_px: digits shorter than this in the image get confidence 0 [px].
        score_floor: template score at which the confidence reaches 0 [−].
        margin_full: best-minus-second score margin at which the confidence is not reduced [−].
        search_px: shifts of the query against each template, at the template height [px].
        min_label_area_frac: smallest label quadrilateral (no-marker path) as a fraction of the image area.
        max_candidates: the largest bright quadrilaterals read (no-marker path), the best reading kept.
    """

    n_digits: int = unit("", 10, "digits in the string")
    marker_size_m: float = unit("m", 0.19, "robot marker side")
    canvas_digit_px: int = unit("px", 40, "digit height in the rectified canvas")
    quad_upsample: float = unit("", 2.0, "canvas / image size of the label quad")
    min_digit_height_px: float = unit("px", 8.0, "shorter digits get confidence 0")
    score_floor: float = unit("", 0.5, "template score of zero confidence")
    margin_full: float = unit("", 0.12, "score margin of full confidence")
    search_px: int = unit("px", 3, "template search half-range")
    min_label_area_frac: float = unit("", 0.002, "smallest label quad / image area")
    max_candidates: int = unit("", 3, "bright quadrilaterals read (no-marker path)")

    def __post_init__(self) -> None:
        owner = "RewardReaderParams"
        check_positive(owner, n_digits=self.n_digits, marker_size_m=self.marker_size_m,
                       canvas_digit_px=self.canvas_digit_px, quad_upsample=self.quad_upsample,
                       margin_full=self.margin_full, min_label_area_frac=self.min_label_area_frac,
                       max_candidates=self.max_candidates)
        check_non_negative(owner, min_digit_height_px=self.min_digit_height_px, search_px=self.search_px)
        if not -1.0 <= self.score_floor < 1.0:
            raise ValueError(f"{owner}.score_floor must be in [-1, 1), got {self.score_floor!r}")


# --- templates -------------------------------------------------------------------------------------------------
def _thickness(spec: RewardLabelSpec, height_px: float) -> int:
    """As ``sim.markers.label_thickness``: the spec's weight (OpenCV ≥ 5) or the stroke in px (OpenCV 4)."""
    return spec.thickness if int(cv2.__version__.split(".")[0]) >= 5 else max(1, round(spec.stroke_px(height_px)))


def _normalise(ink: NDArray[np.float32], bbox: tuple[int, int, int, int], pad: int) -> NDArray[np.float32]:
    """The ink (bright on 0) inside ``bbox`` (x, y, w, h) scaled to ``_TEMPLATE_H`` tall, aspect kept,
    centred in a (_TEMPLATE_H + 2 pad) × (_TEMPLATE_W + 2 pad) canvas."""
    x, y, w, h = bbox
    s = _TEMPLATE_H / h
    wn = max(1, min(_TEMPLATE_W, round(w * s)))
    crop = cv2.resize(ink[y:y + h, x:x + w], (wn, _TEMPLATE_H), interpolation=cv2.INTER_AREA if s < 1 else
                      cv2.INTER_LINEAR)
    out = np.zeros((_TEMPLATE_H + 2 * pad, _TEMPLATE_W + 2 * pad), dtype=np.float32)
    x0 = pad + (_TEMPLATE_W - wn) // 2
    out[pad:pad + _TEMPLATE_H, x0:x0 + wn] = crop
    return out


@functools.lru_cache(maxsize=4)
def digit_templates(spec: RewardLabelSpec = REWARD_LABEL) -> NDArray[np.float32]:
    """(10, _TEMPLATE_H, _TEMPLATE_W) ink templates of the digits 0–9 drawn in the spec's font (bright ink on
    0), each glyph's ink scaled to ``_TEMPLATE_H`` tall with its aspect ratio kept, as the queries are."""
    height = 4 * _TEMPLATE_H
    font, thick = getattr(cv2, spec.font_face), _thickness(spec, height)
    probe = np.zeros((400, 2000), dtype=np.uint8)
    cv2.putText(probe, DIGITS, (50, 300), font, 8.0, 255, thick, cv2.LINE_AA)
    rows = np.flatnonzero((probe >= 128).any(axis=1))
    scale = height / ((rows[-1] - rows[0] + 1) / 8.0)
    out = []
    for d in DIGITS:
        img = np.zeros((3 * height, 3 * height), dtype=np.uint8)
        cv2.putText(img, d, (height, 2 * height), font, scale, 255, thick, cv2.LINE_AA)
        x, y, w, h = cv2.boundingRect((img >= 128).astype(np.uint8))
        t = _normalise(img.astype(np.float32), (x, y, w, h), 0)
        out.append(cv2.GaussianBlur(t, (0, 0), _TEMPLATE_BLUR_SIGMA))
    return np.stack(out)


# --- the reader ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Digit:
    bbox: tuple[int, int, int, int]  # canvas (x, y, w, h)
    digit: str
    confidence: float


class RewardReader:
    """Reads the reward string of one label per image (module docstring).

    Args:
        params: reader settings.
        spec: the label's font and layout (``core.reward_label``), the one the simulator draws.
    """

    def __init__(self, params: RewardReaderParams | None = None, spec: RewardLabelSpec = REWARD_LABEL) -> None:
        self.params, self.spec = params or RewardReaderParams(), spec
        self._templates = digit_templates(spec)

    def read(self, image: ImageLike, t_us: int = 0, *, marker: MarkerDetection | None = None,
             K: ArrayLike | None = None, D: ArrayLike | None = None,
             frame_id: str | None = None) -> TextReading | None:
        """The string on the label in ``image`` (None: no label found).

        Args:
            image: the picture (grey, BGR array or ``Image`` message).
            t_us: capture time [µs], copied into the reading.
            marker: the robot's marker detection in this image: the label is located from its corners and
                read upright; without it the largest bright quadrilateral is read in its best orientation.
            K, D: camera matrix [px] and plumb-bob distortion (k1, k2, p1, p2, k3) of the image, to undistort
                the marker's corners (default: an ideal pinhole, corners used as they are).
            frame_id: of the reading (default the marker's, else ``camera_optical``).
        """
        grey = to_gray(image)
        fid = frame_id or (marker.frame_id if marker is not None else "camera_optical")
        if marker is not None:
            canvas, to_image, corners = self._rectify_from_marker(grey, marker, K, D)
            digits = self._read_canvas(canvas)
            marker_id = int(marker.marker_id)
        else:
            best: tuple[float, list[_Digit], Grey, PointMap, Array] | None = None
            for found in self._label_quads(grey):
                for k in range(4):
                    canvas, to_image, corners = self._rectify_quad(grey, np.roll(found, -k, axis=0))
                    digits = self._read_canvas(canvas)
                    score = sum(d.confidence for d in digits) - 0.5 * abs(len(digits) - self.params.n_digits)
                    if best is None or score > best[0]:
                        best = (score, digits, canvas, to_image, corners)
            if best is None:
                return None
            _, digits, canvas, to_image, corners = best
            marker_id = -1
        if not digits:
            return TextReading(t_us, "", np.zeros(0), math.nan, marker_id, fid, corners)
        heights = self._image_heights(digits, to_image)
        conf = [0.0 if h < self.params.min_digit_height_px else d.confidence
                for d, h in zip(digits, heights, strict=True)]
        return TextReading(t_us, "".join(d.digit for d in digits), np.array(conf), float(np.min(heights)),
                           marker_id, fid, corners)

    # --- rectification -------------------------------------------------------------------------------------
    def _rectify_from_marker(self, grey: Grey, marker: MarkerDetection, K: ArrayLike | None,
                             D: ArrayLike | None) -> tuple[Grey, PointMap, Array]:
        """Canvas of the spec's label box, sampled through the plate → image homography of the marker."""
        p, spec = self.params, self.spec
        obj = spec.marker_corners_m(p.marker_size_m, p.n_digits)
        img = np.asarray(marker.corners, dtype=float)
        if K is not None:
            k, dist = np.asarray(K, dtype=float), np.zeros(5) if D is None else np.asarray(D, dtype=float)
            img = undistort_normalized((img - k[:2, 2]) / np.diag(k)[:2], dist)
        H = cv2.getPerspectiveTransform(obj.astype(np.float32), img.astype(np.float32)).astype(float)
        box = spec.label_box_m(p.marker_size_m, p.n_digits)
        x0, y1 = box[0]
        rho = p.canvas_digit_px / spec.digit_height_m  # canvas px per metre
        w, h = round((box[1, 0] - x0) * rho), round((y1 - box[3, 1]) * rho)

        def to_image(uv: Array) -> Array:
            uv = np.asarray(uv, dtype=float).reshape(-1, 2)
            plate = np.column_stack((x0 + (uv[:, 0] + 0.5) / rho, y1 - (uv[:, 1] + 0.5) / rho, np.ones(len(uv))))
            q = plate @ H.T
            xy = q[:, :2] / q[:, 2:3]
            if K is None:
                return xy
            return project(k, dist, np.column_stack((xy, np.ones(len(xy)))))

        u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
        m = to_image(np.column_stack((u.ravel(), v.ravel()))).reshape(h, w, 2).astype(np.float32)
        canvas = cv2.remap(grey, m[..., 0], m[..., 1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        corners = to_image(np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]]))
        return canvas, to_image, corners

    def _label_quads(self, grey: Grey) -> list[Array]:
        """Corners (4 × 2, clockwise in the image from the top-left-most) of the ``max_candidates`` largest
        bright convex quadrilaterals (a pad or the floor may be brighter than the label: each is read)."""
        _, bright = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
        contours, _ = cv2.findContours(bright, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        found = []
        for c in contours:
            area = cv2.contourArea(c)
            if area < self.params.min_label_area_frac * grey.size:
                continue
            quad = cv2.approxPolyDP(c, 0.02 * cv2.arcLength(c, True), True).reshape(-1, 2)
            if len(quad) != 4 or not cv2.isContourConvex(quad):
                quad = cv2.boxPoints(cv2.minAreaRect(c))
            q = np.asarray(quad, dtype=float)
            centre = q.mean(axis=0)
            q = q[np.argsort(np.arctan2(q[:, 1] - centre[1], q[:, 0] - centre[0]))]  # clockwise (y down)
            found.append((area, np.roll(q, -int(np.argmin(q.sum(axis=1))), axis=0)))
        found.sort(key=lambda f: -f[0])
        return [q for _, q in found[: self.params.max_candidates]]

    def _rectify_quad(self, grey: Grey, quad: Array) -> tuple[Grey, PointMap, Array]:
        """Perspective warp of ``quad`` (its corner 0 taken as the label's top-left) into a canvas."""
        s = self.params.quad_upsample
        w = round(s * 0.5 * (np.linalg.norm(quad[1] - quad[0]) + np.linalg.norm(quad[2] - quad[3])))
        h = round(s * 0.5 * (np.linalg.norm(quad[3] - quad[0]) + np.linalg.norm(quad[2] - quad[1])))
        w, h = max(w, 8), max(h, 8)
        dst = np.array([[0, 0], [w - 1, 0], [w - 1, h - 1], [0, h - 1]], dtype=np.float32)
        H = cv2.getPerspectiveTransform(quad.astype(np.float32), dst)
        canvas = cv2.warpPerspective(grey, H, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        Hinv = np.linalg.inv(H)

        def to_image(uv: Array) -> Array:
            pts = np.asarray(uv, dtype=float).reshape(-1, 1, 2)
            return cv2.perspectiveTransform(pts, Hinv).reshape(-1, 2)

        return canvas, to_image, quad.copy()

    # --- segmentation and classification ---------------------------------------------------------------------
    def _components(self, canvas: Grey) -> list[tuple[int, int, int, int]]:
        """Bounding boxes (x, y, w, h) of the digit-like ink components in reading order."""
        _, ink = cv2.threshold(canvas, 0, 255, cv2.THRESH_BINARY_INV + cv2.THRESH_OTSU)
        n, labels, stats, _ = cv2.connectedComponentsWithStats(ink, connectivity=8)
        H, W = canvas.shape
        boxes = []
        for i in range(1, n):
            x, y, w, h, area = (int(v) for v in stats[i])
            if h < 4 or area < 6 or x == 0 or y == 0 or x + w >= W or y + h >= H or h > 0.95 * H:
                continue  # specks and what the canvas border cuts (the plate's edge, the robot's body)
            boxes.append((i, x, y, w, h))
        if not boxes:
            return []
        hs = np.array([b[4] for b in boxes], dtype=float)
        counts = [(int(np.sum(np.abs(hs - h) <= 0.2 * h)), h) for h in hs]
        _, h_ref = max(counts)
        keep: list[tuple[int, int, int, int]] = []
        for i, x, y, w, h in boxes:
            if abs(h - h_ref) > 0.2 * h_ref:
                continue
            keep += self._split(labels[y:y + h, x:x + w] == i, x, y, h_ref)
        keep.sort(key=lambda b: b[1] + b[3] / 2)
        rows: list[list[tuple[int, int, int, int]]] = []
        for b in keep:
            cy = b[1] + b[3] / 2
            if rows and abs(cy - np.mean([r[1] + r[3] / 2 for r in rows[-1]])) < 0.5 * h_ref:
                rows[-1].append(b)
            else:
                rows.append([b])
        return [b for r in rows for b in sorted(r, key=lambda b: b[0])]

    @staticmethod
    def _split(mask: NDArray[np.bool_], x: int, y: int, h_ref: float) -> list[tuple[int, int, int, int]]:
        """A component wider than one digit (neighbours touching after blur or at low resolution) cut into
        k = round(w / (0.8 h)) parts at the minima of its column ink profile near the even cuts; each part's
        box tightened to its ink. A digit's ink is at most 0.8 h wide (0.78 h: the 4)."""
        h, w = mask.shape
        if w <= 1.0 * h_ref:
            return [(x, y, w, h)]
        k = max(2, round(w / (0.8 * h_ref)))
        col = mask.sum(axis=0).astype(float)
        cuts = [0]
        for j in range(1, k):
            c, r = j * w / k, 0.25 * w / k
            lo, hi = max(cuts[-1] + 1, int(c - r)), min(w - 1, int(c + r) + 1)
            cuts.append(lo + int(np.argmin(col[lo:hi])) if hi > lo else int(c))
        cuts.append(w)
        out = []
        for a, b in itertools.pairwise(cuts):
            part = mask[:, a:b]
            rows = np.flatnonzero(part.any(axis=1))
            cols = np.flatnonzero(part.any(axis=0))
            if len(rows) and len(cols):
                out.append((x + a + int(cols[0]), y + int(rows[0]), int(cols[-1] - cols[0] + 1),
                            int(rows[-1] - rows[0] + 1)))
        return out

    def _read_canvas(self, canvas: Grey) -> list[_Digit]:
        ink = 255.0 - canvas.astype(np.float32)
        pad = self.params.search_px
        out = []
        for bbox in self._components(canvas):
            q = _normalise(ink, bbox, pad)
            scores = np.array([float(cv2.matchTemplate(q, t, cv2.TM_CCOEFF_NORMED).max()) for t in self._templates])
            order = np.argsort(scores)[::-1]
            s1, s2 = scores[order[0]], scores[order[1]]
            p = self.params
            conf = float(np.clip((s1 - p.score_floor) / (1.0 - p.score_floor), 0.0, 1.0)
                         * np.clip((s1 - s2) / p.margin_full, 0.0, 1.0))
            out.append(_Digit(bbox, DIGITS[int(order[0])], conf))
        return out

    @staticmethod
    def _image_heights(digits: list[_Digit], to_image: PointMap) -> Array:
        """Image height [px] of each digit: distance between its box's top and bottom centres mapped back."""
        top = np.array([(x + w / 2 - 0.5, y - 0.5) for x, y, w, h in (d.bbox for d in digits)])
        bottom = top + np.array([(0.0, float(d.bbox[3])) for d in digits])
        return np.linalg.norm(to_image(bottom) - to_image(top), axis=1)


def read_reward_string(image: ImageLike, t_us: int = 0, *, marker: MarkerDetection | None = None,
                       K: ArrayLike | None = None, D: ArrayLike | None = None,
                       params: RewardReaderParams | None = None) -> TextReading | None:
    """One-shot ``RewardReader(params).read(image, t_us, marker=marker, K=K, D=D)``."""
    return RewardReader(params).read(image, t_us, marker=marker, K=K, D=D)


__all__ = ["RewardReader", "RewardReaderParams", "digit_templates", "read_reward_string"]
