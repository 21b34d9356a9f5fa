"""Messages between the team's nodes in a contest mission: the ground station's sightings over the radio link,
the PTZ pointing it commands and the mission's state transitions (each with its reason, for the log).

Logged as our own ``uavgnc_msgs`` types (``uavgnc.io.ros2_convert_mission``): no standard ROS 2 type carries a
map-frame sighting of an identified marker with its covariance, or a state-machine transition.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from uavgnc.core.messages import Message

Array = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class TargetSighting(Message):
    """A marker seen by a team camera, put in ``map``: ``position`` [m] of the marker centre, ``covariance``
    (3 × 3) [m²], ``t_us`` the capture time, ``source`` the camera (``ptz``, ...)."""

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/TargetSighting"
    t_us: int
    marker_id: int
    position: Array
    covariance: Array = field(default_factory=lambda: np.full((3, 3), np.nan))
    source: str = "ptz"

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", np.asarray(self.position, dtype=float).reshape(3))
        object.__setattr__(self, "covariance", np.asarray(self.covariance, dtype=float).reshape(3, 3))


@dataclass(frozen=True)
class PtzCommand(Message):
    """Where the ground station points the PTZ: pan (ENU azimuth of the optical axis) and tilt (below the
    horizontal) [rad], zoom factor [-]."""

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/PtzCommand"
    t_us: int
    pan_rad: float
    tilt_rad: float
    zoom: float


@dataclass(frozen=True)
class MissionState(Message):
    """A transition of the mission's state machine: from ``previous`` to ``state`` because of ``reason``."""

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/MissionState"
    t_us: int
    state: str
    previous: str
    reason: str
