"""ROS 2 field builders shared by the converters of ``uavgnc.io.ros2_convert``: time stamps, headers, vectors,
quaternions (w, x, y, z) → ``{x, y, z, w}`` and row-major covariances."""

from __future__ import annotations

from typing import Any

import numpy as np

RosDict = dict[str, Any]


def stamp(t_us: int) -> RosDict:
    """``builtin_interfaces/Time`` of an integer microsecond time."""
    sec, usec = divmod(int(t_us), 1_000_000)
    return {"sec": sec, "nanosec": usec * 1000}

def header(t_us: int, frame_id: str = "") -> RosDict:
    """``std_msgs/Header``."""
    return {"stamp": stamp(t_us), "frame_id": frame_id}

def xyz(v: np.ndarray) -> RosDict:
    """``geometry_msgs/Vector3`` or ``Point`` of a 3-vector."""
    x, y, z = v.tolist() if isinstance(v, np.ndarray) else v  # tolist: Python floats without per-item float()
    return {"x": float(x), "y": float(y), "z": float(z)}

def quat_xyzw(q: np.ndarray) -> RosDict:
    """``geometry_msgs/Quaternion`` of a Hamilton quaternion (w, x, y, z)."""
    w, x, y, z = q.tolist() if isinstance(q, np.ndarray) else q
    return {"x": float(x), "y": float(y), "z": float(z), "w": float(w)}

def covariance(c: np.ndarray | None, n: int) -> list[float]:
    """Row-major ``n × n`` covariance, all zeros (ROS: unknown) when ``c`` is None."""
    return [0.0] * (n * n) if c is None else np.asarray(c, dtype=float).reshape(n * n).tolist()
