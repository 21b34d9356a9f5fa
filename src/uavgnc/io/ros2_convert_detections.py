"""Detection messages → ``uavgnc_msgs/*Detection`` ROS 2 dictionaries (corners flattened row-major, an absent pose
as ``has_pose = false`` and NaN fields; see ``uavgnc.io.ros2_convert``'s docstring)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from uavgnc.core.detections import (
    MarkerDetection,
    PoleDetection,
    PoseWithCovariance,
    QrDetection,
    TapeSquareDetection,
    TextReading,
)
from uavgnc.io.ros2_fields import RosDict, covariance, header, quat_xyzw, xyz


def _pose_fields(pose: PoseWithCovariance | None) -> RosDict:
    """``has_pose`` and ``pose`` (geometry_msgs/PoseWithCovariance); no pose → false and all NaN."""
    if pose is None:
        nan3 = {"x": math.nan, "y": math.nan, "z": math.nan}
        no_pose = {"pose": {"position": nan3, "orientation": {**nan3, "w": math.nan}}, "covariance": [math.nan] * 36}
        return {"has_pose": False, "pose": no_pose}
    return {
        "has_pose": True,
        "pose": {
            "pose": {"position": xyz(pose.position), "orientation": quat_xyzw(pose.orientation)},
            "covariance": covariance(pose.covariance, 6),
        },
    }

def _corners(c: np.ndarray) -> list[float]:
    """4 × 2 pixel corners → x0, y0, x1, y1, x2, y2, x3, y3."""
    return [float(v) for v in np.asarray(c, dtype=float).reshape(8)]

def _marker_detection(m: MarkerDetection) -> RosDict:
    return {
        "header": header(m.t_us, m.frame_id), "dictionary": m.dictionary, "id": int(m.marker_id),
        "corners": _corners(m.corners), "marker_size": float(m.marker_size_m),
        "pixel_sigma": float(m.pixel_sigma_px), "reprojection_error": float(m.reprojection_error_px),
        **_pose_fields(m.pose),
    }

def _qr_detection(m: QrDetection) -> RosDict:
    return {
        "header": header(m.t_us, m.frame_id), "text": m.text, "corners": _corners(m.corners),
        "size": float(m.size_m), "pixel_sigma": float(m.pixel_sigma_px),
        "reprojection_error": float(m.reprojection_error_px), **_pose_fields(m.pose),
    }

def _pole_detection(m: PoleDetection) -> RosDict:
    return {
        "header": header(m.t_us, m.frame_id), "color": m.color, "azimuth": float(m.azimuth_rad),
        "elevation": float(m.elevation_rad), "distance": float(m.distance_m), "point": xyz(m.axis_point_m),
        "bbox": [int(v) for v in m.bbox_px], "area": int(m.area_px), "full_height": bool(m.full_height),
    }

def _tape_square_detection(m: TapeSquareDetection) -> RosDict:
    return {
        "header": header(m.t_us, m.frame_id), "center_px": [float(v) for v in m.center_px],
        "corners": _corners(m.corners), "center": xyz(m.center_m), "side": float(m.side_m),
        "count": int(m.count),
    }

def _text_reading(m: TextReading) -> RosDict:
    return {
        "header": header(m.t_us, m.frame_id), "text": m.text, "confidence": [float(c) for c in m.confidence],
        "min_digit_height": float(m.min_digit_height_px), "marker_id": int(m.marker_id),
        "corners": _corners(m.corners),
    }


#: detection message class → (ROS 2 datatype, converter)
DETECTION_CONVERTERS: dict[type, tuple[str, Callable[[Any], RosDict]]] = {
    MarkerDetection: ("uavgnc_msgs/msg/MarkerDetection", _marker_detection),
    QrDetection: ("uavgnc_msgs/msg/QrDetection", _qr_detection),
    PoleDetection: ("uavgnc_msgs/msg/PoleDetection", _pole_detection),
    TapeSquareDetection: ("uavgnc_msgs/msg/TapeSquareDetection", _tape_square_detection),
    TextReading: ("uavgnc_msgs/msg/TextReading", _text_reading),
}
