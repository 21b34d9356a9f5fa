"""Detection messages of the perception layer: fiducial markers, QR codes, coloured poles, taped squares.

They live in ``core`` so that both the image detectors (``uavgnc.perception``) and the simulator's geometric
fast mode (``uavgnc.sim``) produce the same types. Frames: ``frame_id`` is a camera optical frame (x right,
y down, z forward); pixel coordinates put the centre of pixel (i, j) at (i, j), as OpenCV does. ``ROS_TYPE``
names the ``uavgnc_msgs`` type each class is logged as; the ``.msg`` definitions and converters live in
``uavgnc.io.ros2_msgdefs`` and ``uavgnc.io.ros2_convert``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.messages import Message
from uavgnc.core.rotations import quat_normalize

Array = NDArray[np.float64]


def _ro(a: ArrayLike, shape: tuple[int, ...]) -> Array:
    out = np.array(a, dtype=float).reshape(shape)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class PoseWithCovariance:
    """Pose of an object frame in the camera frame (geometry_msgs/PoseWithCovariance).

    ``position`` [m] and ``orientation`` (w, x, y, z) give ``T_CO``. ``covariance`` is 6 × 6 over
    (x, y, z, rotation about x, y, z) [m², m·rad, rad²], the rotation error ``δθ`` defined by
    ``R_true = Exp(δθ) R_est`` (a perturbation about the axes of the parent frame, as ROS reads it).
    """

    position: Array
    orientation: Array
    covariance: Array = field(default_factory=lambda: np.full((6, 6), math.nan))

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _ro(self.position, (3,)))
        object.__setattr__(self, "orientation", _ro(quat_normalize(self.orientation), (4,)))
        object.__setattr__(self, "covariance", _ro(self.covariance, (6, 6)))

    def to_dict(self) -> dict[str, list[float] | list[list[float]]]:
        """Plain lists for JSON: ``position``, ``orientation_wxyz``, ``covariance`` (6 × 6)."""
        return {"position": self.position.tolist(), "orientation_wxyz": self.orientation.tolist(),
                "covariance": self.covariance.tolist()}


@dataclass(frozen=True, eq=False)
class MarkerDetection(Message):
    """A fiducial marker (ArUco or AprilTag) seen in one image.

    ``corners`` (4 × 2) [px] are in OpenCV's order: the marker's own top-left, top-right, bottom-right,
    bottom-left (clockwise in the image for a marker seen from its front). ``pose`` is ``T_CM`` of the marker
    frame (origin at the centre, x to the marker's right, y to its top, z out of its face) in ``frame_id``,
    None without intrinsics and marker size. ``pixel_sigma_px`` is the corner noise the covariance assumes;
    ``reprojection_error_px`` the RMS corner residual of the pose.
    """

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/MarkerDetection"
    t_us: int
    marker_id: int
    corners: Array
    dictionary: str
    frame_id: str = "camera_optical"
    pose: PoseWithCovariance | None = None
    marker_size_m: float = math.nan
    pixel_sigma_px: float = math.nan
    reprojection_error_px: float = math.nan

    def __post_init__(self) -> None:
        object.__setattr__(self, "corners", _ro(self.corners, (4, 2)))

    @property
    def center_px(self) -> Array:
        """Centre [px]: intersection of the diagonals (the projection of the marker centre)."""
        return diagonal_intersection(self.corners)


@dataclass(frozen=True, eq=False)
class QrDetection(Message):
    """A decoded QR code; ``corners`` (4 × 2) [px] in the code's tl, tr, br, bl order, ``pose`` as for
    :class:`MarkerDetection` with ``size_m`` the side of the symbol without its quiet zone."""

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/QrDetection"
    t_us: int
    text: str
    corners: Array
    frame_id: str = "camera_optical"
    pose: PoseWithCovariance | None = None
    size_m: float = math.nan
    pixel_sigma_px: float = math.nan
    reprojection_error_px: float = math.nan

    def __post_init__(self) -> None:
        object.__setattr__(self, "corners", _ro(self.corners, (4, 2)))

    @property
    def center_px(self) -> Array:
        return diagonal_intersection(self.corners)


@dataclass(frozen=True, eq=False)
class PoleDetection(Message):
    """A coloured pole (thesis §4.2.2) seen by one camera.

    ``azimuth_rad``, ``elevation_rad`` and ``distance_m`` are eq. 4.5–4.7 evaluated in the forward-left-up
    axes of the camera levelled (for a level camera: x = z_C, y = −x_C, z = −y_C): azimuth positive to the
    left, elevation positive up, distance the horizontal range to the pole axis. ``axis_point_m`` [m] is the
    pole axis point at the image row of the blob centroid, in the optical frame ``frame_id``.
    ``bbox_px`` = (x, y, w, h) of the blob; ``full_height``: the whole pole is in the image and its height,
    not its width, gave the distance.
    """

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/PoleDetection"
    t_us: int
    color: str
    azimuth_rad: float
    elevation_rad: float
    distance_m: float
    axis_point_m: Array
    bbox_px: tuple[int, int, int, int]
    area_px: int
    full_height: bool = False
    frame_id: str = "camera_optical"

    def __post_init__(self) -> None:
        object.__setattr__(self, "axis_point_m", _ro(self.axis_point_m, (3,)))


@dataclass(frozen=True, eq=False)
class TapeSquareDetection(Message):
    """The nearest white-tape floor square (thesis §4.4.3, Fig. 4.40).

    ``center_px`` [px] is the square centre in the image; ``corners`` (4 × 2) [px] its inner tape corners;
    ``center_m`` [m] the centre on the floor in the optical frame (NaN without intrinsics and height);
    ``side_m`` the mean side length on the floor (NaN likewise); ``count`` the squares found in the image.
    """

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/TapeSquareDetection"
    t_us: int
    center_px: Array
    corners: Array
    center_m: Array = field(default_factory=lambda: np.full(3, math.nan))
    side_m: float = math.nan
    count: int = 1
    frame_id: str = "camera_optical"

    def __post_init__(self) -> None:
        object.__setattr__(self, "center_px", _ro(self.center_px, (2,)))
        object.__setattr__(self, "corners", _ro(self.corners, (4, 2)))
        object.__setattr__(self, "center_m", _ro(self.center_m, (3,)))


def diagonal_intersection(corners: ArrayLike) -> Array:
    """Intersection [px] of the diagonals 0–2 and 1–3 of a quadrilateral (the image of a square's centre)."""
    c = np.asarray(corners, dtype=float).reshape(4, 2)
    d1, d2 = c[2] - c[0], c[3] - c[1]
    A = np.column_stack((d1, -d2))
    if abs(np.linalg.det(A)) < 1e-12:
        return c.mean(axis=0)
    s, _ = np.linalg.solve(A, c[1] - c[0])
    return c[0] + s * d1


@dataclass(frozen=True, eq=False)
class TextReading(Message):
    """A string read from one image: the LDC 2021 intruder's reward label (thesis §4.3, ``core.reward_label``).

    ``text`` holds the characters read in reading order; ``confidence`` (one per character, in [0, 1]) is the
    reader's belief that the character is right (``perception.reward_reading``: template-match score and
    margin; ``sim.label_view``: one minus the modelled misread probability). ``min_digit_height_px`` is the
    smallest character height in the image [px]; ``marker_id`` the id of the robot's marker the label was
    found next to (−1: unknown); ``corners`` (4 × 2) [px] the label's quadrilateral (tl, tr, br, bl as read
    upright; NaN: unknown). A low-confidence reading is retaken (``confident``).
    """

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/TextReading"
    t_us: int
    text: str
    confidence: Array
    min_digit_height_px: float = math.nan
    marker_id: int = -1
    frame_id: str = "camera_optical"
    corners: Array = field(default_factory=lambda: np.full((4, 2), math.nan))

    def __post_init__(self) -> None:
        object.__setattr__(self, "confidence", _ro(self.confidence, (len(self.text),)))
        object.__setattr__(self, "corners", _ro(self.corners, (4, 2)))

    @property
    def min_confidence(self) -> float:
        """Smallest per-character confidence (0 for an empty reading)."""
        return float(self.confidence.min()) if len(self.text) else 0.0

    def confident(self, threshold: float = 0.5, length: int = 10) -> bool:
        """Whether every one of ``length`` characters was read with a confidence of at least ``threshold``."""
        return len(self.text) == length and self.min_confidence >= threshold
