"""The intruder robot's reward label (LDC 2021, thesis §4.3; ARENAS.md): one font and layout spec shared by
the simulator that draws it (``sim.markers``), the image reader (``perception.reward_reading``) and the
geometric readability model of the fast mode and the referee (``sim.label_view``).

The label is the 10-digit reward string (digit i = points of a valid landing on pad i) printed in black on
the robot's white top plate, under its ArUco marker: **black digits 4 cm tall** (ink height, baseline to
top of the tallest digit) in OpenCV's ``FONT_HERSHEY_SIMPLEX`` at ``thickness`` 1 (OpenCV ≥ 5 draws it as
its built-in regular-weight sans-serif face, whose stems are 0.133 of the digit height: 5.3 mm; OpenCV 4
draws Hershey strokes, given ``stroke_m`` as their thickness), two rows of five digits on a fixed pitch,
each digit centred in its cell. The plate is long enough for both the marker and the label (a plain
19 cm marker and 10 digits of 4 cm in one row would need a 36 cm plate across a Ø 35 cm robot).

Plate coordinates (this module's frame ``P``): origin at the plate centre, x along the plate's x side,
y along its y side, in metres, seen from above (the marker's top edge towards +y, the text upright for a
reader at −y). The marker centre sits at ``y = MARKER_SHIFT × plate_y`` (``sim.markers`` and
``sim.virtual_view`` locate it there). Boxes are returned as corners (tl, tr, br, bl) seen upright.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from uavgnc.core.params import check_positive, unit

Array = NDArray[np.float64]

#: the marker's centre is shifted toward the plate's +y edge by this fraction of the plate's y side
MARKER_SHIFT = 0.1
#: plate x side over the marker side without a label (the white rim around the robot's marker)
PLATE_RIM = 1.25
DIGITS = "0123456789"


@dataclass(frozen=True)
class RewardLabelSpec:
    """Font and layout of the reward label (module docstring; ARENAS.md: 4 cm black digits, sans-serif).

    Attributes:
        font_face: name of the OpenCV font (``cv2.<font_face>``) both the drawing and the reader's templates use.
        thickness: ``cv2.putText`` thickness of the drawing (1: OpenCV 5's regular weight).
        digit_height_m: ink height of a digit [m] (ARENAS.md: 0.04).
        stroke_m: stroke (stem) width of the drawn digits [m]; the blur criterion compares the motion blur
            with it (measured: 0.133 × the ink height for OpenCV 5's regular sans).
        pitch_m: distance between the centres of neighbouring digits in a row [m] (ink width ≈ 0.7 h).
        row_gap_m: ink gap between the two rows [m].
        digits_per_row: digits in a row (10 digits: two rows of five).
        marker_gap_m: gap from the marker's bottom edge to the top of the first row [m] (keeps the ArUco's
            white quiet zone around it).
        edge_margin_m: white margin from the last row and the row ends to the plate's edge [m].
        label_pad_m: white padding of the label box around the digit cells [m].
        texels_per_m: texture resolution of a labelled plate [texel/m] (64 texels per digit height).
    """

    font_face: str = unit("", "FONT_HERSHEY_SIMPLEX", "OpenCV font")
    thickness: int = unit("", 1, "cv2.putText thickness")
    digit_height_m: float = unit("m", 0.04, "ink height of a digit")
    stroke_m: float = unit("m", 0.0053, "stroke width")
    pitch_m: float = unit("m", 0.034, "digit centre spacing")
    row_gap_m: float = unit("m", 0.012, "gap between rows")
    digits_per_row: int = unit("", 5, "digits per row")
    marker_gap_m: float = unit("m", 0.02, "marker bottom edge to first row")
    edge_margin_m: float = unit("m", 0.01, "margin to the plate edge")
    label_pad_m: float = unit("m", 0.006, "label box padding around the digit cells")
    texels_per_m: float = unit("1/m", 1600.0, "texture resolution of a labelled plate")

    def __post_init__(self) -> None:
        owner = "RewardLabelSpec"
        check_positive(owner, digit_height_m=self.digit_height_m, stroke_m=self.stroke_m, pitch_m=self.pitch_m,
                       digits_per_row=self.digits_per_row, texels_per_m=self.texels_per_m,
                       thickness=self.thickness)
        if self.stroke_m >= self.digit_height_m / 2:
            raise ValueError(f"{owner}.stroke_m must be < digit_height_m / 2, got {self.stroke_m!r}")

    # --- layout -----------------------------------------------------------------------------------------
    def rows(self, n_digits: int) -> int:
        return max(1, math.ceil(n_digits / self.digits_per_row))

    def block_size_m(self, n_digits: int) -> tuple[float, float]:
        """(width, height) [m] of the digit cells of an ``n_digits`` label."""
        r = self.rows(n_digits)
        return min(n_digits, self.digits_per_row) * self.pitch_m, r * self.digit_height_m + (r - 1) * self.row_gap_m

    def plate_size_m(self, marker_size_m: float, n_digits: int) -> tuple[float, float]:
        """(x, y) sides [m] of a top plate carrying a marker of side ``marker_size_m`` and an ``n_digits`` label
        (``n_digits`` = 0: the square plate of a marker alone). The y side puts the marker centre at
        ``MARKER_SHIFT × y`` and leaves the label plus ``edge_margin_m`` below it."""
        side = PLATE_RIM * marker_size_m
        if n_digits <= 0:
            return side, side
        bw, bh = self.block_size_m(n_digits)
        below = marker_size_m / 2 + self.marker_gap_m + bh + self.edge_margin_m
        return max(side, bw + 2 * self.edge_margin_m), max(side, below / (0.5 + MARKER_SHIFT))

    def marker_center_m(self, marker_size_m: float, n_digits: int) -> Array:
        """Marker centre (x, y) [m] in plate coordinates."""
        return np.array([0.0, MARKER_SHIFT * self.plate_size_m(marker_size_m, n_digits)[1]])

    def marker_corners_m(self, marker_size_m: float, n_digits: int) -> Array:
        """Marker corners (4 × 2) [m] in plate coordinates, in OpenCV's order (the marker's tl, tr, br, bl)."""
        c, h = self.marker_center_m(marker_size_m, n_digits), marker_size_m / 2
        return c + np.array([[-h, h], [h, h], [h, -h], [-h, -h]])

    def digit_boxes_m(self, marker_size_m: float, n_digits: int) -> Array:
        """Cells of the digits (n × 4 × 2) [m] in plate coordinates, reading order, each ``pitch_m`` wide and
        ``digit_height_m`` tall (the ink's height; its width is ≈ 0.7 h, centred), corners tl, tr, br, bl."""
        top0 = self.marker_center_m(marker_size_m, n_digits)[1] - marker_size_m / 2 - self.marker_gap_m
        out = np.empty((n_digits, 4, 2))
        for i in range(n_digits):
            r, c = divmod(i, self.digits_per_row)
            in_row = min(self.digits_per_row, n_digits - r * self.digits_per_row)
            xc = (c - (in_row - 1) / 2) * self.pitch_m
            top = top0 - r * (self.digit_height_m + self.row_gap_m)
            x0, x1, y1 = xc - self.pitch_m / 2, xc + self.pitch_m / 2, top - self.digit_height_m
            out[i] = [[x0, top], [x1, top], [x1, y1], [x0, y1]]
        return out

    def label_box_m(self, marker_size_m: float, n_digits: int) -> Array:
        """The label (4 × 2) [m]: the digit cells' bounding box padded by ``label_pad_m``, corners tl, tr, br, bl."""
        b = self.digit_boxes_m(marker_size_m, n_digits).reshape(-1, 2)
        x0, y0 = b.min(axis=0) - self.label_pad_m
        x1, y1 = b.max(axis=0) + self.label_pad_m
        return np.array([[x0, y1], [x1, y1], [x1, y0], [x0, y0]])

    def stroke_px(self, digit_height_px: float) -> float:
        """Stroke width [px] of a digit imaged ``digit_height_px`` tall."""
        return digit_height_px * self.stroke_m / self.digit_height_m


#: the spec of the built-in arenas (ARENAS.md)
REWARD_LABEL = RewardLabelSpec()


def check_reward_string(text: str, spec: RewardLabelSpec = REWARD_LABEL) -> None:
    """Raise ``ValueError`` unless ``text`` is digits only and fits the spec's two rows."""
    if not text or any(ch not in DIGITS for ch in text):
        raise ValueError(f"a reward label must be digits 0-9, got {text!r}")
    if len(text) > 2 * spec.digits_per_row:
        raise ValueError(f"a reward label has at most {2 * spec.digits_per_row} digits, got {len(text)}")


__all__ = ["DIGITS", "MARKER_SHIFT", "PLATE_RIM", "REWARD_LABEL", "RewardLabelSpec", "check_reward_string"]
