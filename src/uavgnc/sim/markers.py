"""Marker images for the world's textures, drawn by OpenCV's own generators (thesis §4.2–4.4, §5.2).

A marker is written ``aruco:<id>`` or ``qr:<text>`` (``Pad.marker``). ArUco markers come from
``cv2.aruco.generateImageMarker`` with the dictionary ``ARUCO_DICTIONARY`` (default ``DICT_4X4_50``: the
ids of the contests, 1–26, fit, and its 6 × 6 modules, border included, are the largest for a given marker
side, which keeps the 19 cm robot markers decodable at QQVGA); QR codes from ``cv2.QRCodeEncoder``.

Sizes: an ArUco ``marker_size_m`` is the side of its black outer border (the length PnP needs); a QR
``marker_size_m`` is the side of the symbol without its quiet zone. Images are RGB uint8, row 0 at the far
(+y) edge of a texture seen from its outer side, as MuJoCo maps 2-D textures on a box face.
"""

from __future__ import annotations

import functools

import cv2
import numpy as np
from numpy.typing import NDArray

from uavgnc.core.reward_label import DIGITS, REWARD_LABEL, RewardLabelSpec

Rgb = tuple[float, float, float]
Image8 = NDArray[np.uint8]

ARUCO_DICTIONARY = "DICT_4X4_50"
_MODULE_PX = 16  # texels per marker module: sharp edges at VGA from ~0.3 m
_MAX_TEXTURE_PX = 1024


def parse_marker(marker: str) -> tuple[str, str]:
    """``("aruco", "7")`` / ``("qr", "LDC-01")`` of a marker string; ``ValueError`` naming it otherwise."""
    kind, sep, payload = marker.partition(":")
    if not sep or kind not in ("aruco", "qr") or not payload:
        raise ValueError(f"marker must be 'aruco:<id>' or 'qr:<text>', got {marker!r}")
    if kind == "aruco" and not payload.isdigit():
        raise ValueError(f"an ArUco marker id must be a non-negative integer, got {marker!r}")
    return kind, payload


@functools.lru_cache(maxsize=8)
def aruco_dictionary(name: str = ARUCO_DICTIONARY) -> cv2.aruco.Dictionary:
    """OpenCV's predefined dictionary ``name`` (with or without ``DICT_``, any case)."""
    want = name.upper() if name.upper().startswith("DICT_") else f"DICT_{name.upper()}"
    key = next((k for k in dir(cv2.aruco) if k.startswith("DICT_") and k.upper() == want), None)
    if key is None:
        raise ValueError(f"unknown ArUco dictionary {name!r}")
    return cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, key))


def check_marker(marker: str, dictionary: str = ARUCO_DICTIONARY) -> None:
    """Raise ``ValueError`` if ``marker`` cannot be drawn (bad syntax, id outside the dictionary)."""
    kind, payload = parse_marker(marker)
    if kind == "aruco":
        n = aruco_dictionary(dictionary).bytesList.shape[0]
        if int(payload) >= n:
            raise ValueError(f"ArUco id {payload} is outside {dictionary} (ids 0-{n - 1}), in {marker!r}")


def _symbol(marker: str, dictionary: str) -> tuple[Image8, int, int]:
    """(grey image, modules across the sized part, modules of quiet zone already drawn) of a marker."""
    kind, payload = parse_marker(marker)
    if kind == "aruco":
        d = aruco_dictionary(dictionary)
        modules = d.markerSize + 2
        img = cv2.aruco.generateImageMarker(d, int(payload), modules * _MODULE_PX, borderBits=1)
        return img, modules, 0
    qr = cv2.QRCodeEncoder.create().encode(payload)  # one pixel per module, quiet zone included
    dark = np.argwhere(qr < 128)
    quiet = int(dark.min())
    modules = qr.shape[0] - 2 * quiet
    img = cv2.resize(qr, None, fx=_MODULE_PX, fy=_MODULE_PX, interpolation=cv2.INTER_NEAREST)
    return img, modules, quiet


def marker_texture(marker: str, marker_size_m: float, plate_size_m: tuple[float, float], background: Rgb,
                   margin_modules: float = 1.0, dictionary: str = ARUCO_DICTIONARY, label: str = "") -> Image8:
    """RGB texture of a rectangular plate (x × y [m]) with ``marker`` centred on it.

    Args:
        marker: ``aruco:<id>`` or ``qr:<text>``.
        marker_size_m: sized side of the marker [m] (see the module docstring).
        plate_size_m: (along x, along y) of the textured face [m].
        background: plate colour, RGB in [0, 1] (cyan or blue pads, white robot tops).
        margin_modules: white quiet zone drawn around the marker [modules] (a printed sheet); QR codes
            keep at least the 2 modules OpenCV's encoder draws.
        dictionary: ArUco dictionary name.
        label: optional reward string printed in black under the marker in the font and layout of
            ``core.reward_label.REWARD_LABEL`` (4 cm digits, two rows of five), for a plate of that spec's
            ``plate_size_m``; the texture then has at least the spec's ``texels_per_m``.
    """
    img, modules, quiet = _symbol(marker, dictionary)
    px_per_m = modules * _MODULE_PX / marker_size_m
    if label:
        px_per_m = max(px_per_m, REWARD_LABEL.texels_per_m)
    w, h = (round(s * px_per_m) for s in plate_size_m)
    scale = min(1.0, _MAX_TEXTURE_PX / max(w, h))
    px_per_m *= scale
    w, h = max(1, round(plate_size_m[0] * px_per_m)), max(1, round(plate_size_m[1] * px_per_m))
    side = round(marker_size_m * px_per_m)
    plate = np.empty((h, w, 3), dtype=np.uint8)
    plate[:] = np.round(np.asarray(background) * 255).astype(np.uint8)
    module_px = side / modules
    margin = max(margin_modules, float(quiet)) * module_px
    cx, cy = w / 2.0, h / 2.0
    if label:
        cy = h / 2.0 - 0.1 * h  # make room for the text underneath
    x0, y0 = round(cx - side / 2 - margin), round(cy - side / 2 - margin)
    x1, y1 = round(cx + side / 2 + margin), round(cy + side / 2 + margin)
    plate[max(0, y0):y1, max(0, x0):x1] = 255
    q = quiet * _MODULE_PX
    core = img[q: img.shape[0] - q, q: img.shape[1] - q]
    sym = cv2.resize(core, (side, side), interpolation=cv2.INTER_NEAREST)
    mx, my = round(cx - side / 2), round(cy - side / 2)
    plate[my:my + side, mx:mx + side] = sym[..., None]
    if label:
        put_reward_label(plate, label, px_per_m, marker_size_m)
    return plate


def label_thickness(stroke_px: float, spec: RewardLabelSpec = REWARD_LABEL) -> int:
    """``cv2.putText`` thickness of the label font: the spec's (a weight in OpenCV ≥ 5, whose regular sans
    has the spec's stroke), or the stroke width in pixels for OpenCV 4's Hershey strokes."""
    return spec.thickness if int(cv2.__version__.split(".")[0]) >= 5 else max(1, round(stroke_px))


def _glyph(ch: str, height_px: float, spec: RewardLabelSpec) -> tuple[Image8, float, int]:
    """(white canvas with ``ch`` drawn black, ink centre column, ink bottom row) at ink height ``height_px``:
    the font scale makes the tallest digit's ink (grey < 128) ``height_px`` tall."""
    font, thick = getattr(cv2, spec.font_face), label_thickness(spec.stroke_px(height_px), spec)
    scale = height_px / _ink_height_per_scale(spec.font_face, thick)
    n = int(3 * height_px) + 8
    canvas = np.full((n, n), 255, dtype=np.uint8)
    cv2.putText(canvas, ch, (n // 3, 2 * n // 3), font, scale, 0, thick, cv2.LINE_AA)
    rows, cols = np.flatnonzero((canvas < 128).any(axis=1)), np.flatnonzero((canvas < 128).any(axis=0))
    return canvas, (cols[0] + cols[-1] + 1) / 2.0, int(rows[-1]) + 1


@functools.lru_cache(maxsize=8)
def _ink_height_per_scale(font_face: str, thickness: int) -> float:
    """Ink height [px] of the tallest digit per unit font scale, measured at scale 8."""
    img = np.full((400, 2000), 255, dtype=np.uint8)
    cv2.putText(img, DIGITS, (50, 300), getattr(cv2, font_face), 8.0, 0, thickness, cv2.LINE_AA)
    rows = np.flatnonzero((img < 128).any(axis=1))
    return (rows[-1] - rows[0] + 1) / 8.0


def put_reward_label(plate: Image8, text: str, px_per_m: float, marker_size_m: float,
                     spec: RewardLabelSpec = REWARD_LABEL) -> None:
    """Draw ``text`` black on ``plate`` (a texture of ``px_per_m`` texels per metre, row 0 at the plate's +y
    edge) in the cells of ``spec.digit_boxes_m``: each glyph's ink centred across its cell, its bottom on
    the cell's bottom edge, the tallest digits ``spec.digit_height_m`` tall."""
    h, w = plate.shape[:2]
    boxes = spec.digit_boxes_m(marker_size_m, len(text))
    for ch, box in zip(text, boxes, strict=True):
        canvas, ink_cx, ink_bottom = _glyph(ch, spec.digit_height_m * px_per_m, spec)
        col = w / 2.0 + float(box[:, 0].mean()) * px_per_m
        row = h / 2.0 - float(box[2, 1]) * px_per_m
        c0, r0 = round(col - ink_cx), round(row - ink_bottom)
        n = canvas.shape[0]
        ys, xs = slice(max(0, r0), min(h, r0 + n)), slice(max(0, c0), min(w, c0 + n))
        sub = canvas[ys.start - r0: ys.stop - r0, xs.start - c0: xs.stop - c0]
        plate[ys, xs] = np.minimum(plate[ys, xs], sub[..., None])


def plain_texture(rgb: Rgb, px: int = 8) -> Image8:
    """A uniform RGB texture (placeholder size ``px`` × ``px``)."""
    out = np.empty((px, px, 3), dtype=np.uint8)
    out[:] = np.round(np.asarray(rgb) * 255).astype(np.uint8)
    return out
