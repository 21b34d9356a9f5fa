"""Mission messages (``core.mission_messages``) → ``uavgnc_msgs`` ROS 2 dictionaries."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from uavgnc.core.mission_messages import MissionState, PtzCommand, TargetSighting
from uavgnc.io.ros2_fields import RosDict, header, xyz


def _target_sighting(m: TargetSighting) -> RosDict:
    return {"header": header(m.t_us, "map"), "id": int(m.marker_id), "source": m.source,
            "position": xyz(m.position), "covariance": [float(v) for v in np.asarray(m.covariance).reshape(9)]}


def _ptz_command(m: PtzCommand) -> RosDict:
    return {"header": header(m.t_us, "map"), "pan": float(m.pan_rad), "tilt": float(m.tilt_rad),
            "zoom": float(m.zoom)}


def _mission_state(m: MissionState) -> RosDict:
    return {"header": header(m.t_us, "map"), "state": m.state, "previous": m.previous, "reason": m.reason}


MISSION_CONVERTERS: dict[type, tuple[str, Callable[[Any], RosDict]]] = {
    TargetSighting: (TargetSighting.ROS_TYPE, _target_sighting),
    PtzCommand: (PtzCommand.ROS_TYPE, _ptz_command),
    MissionState: (MissionState.ROS_TYPE, _mission_state),
}
