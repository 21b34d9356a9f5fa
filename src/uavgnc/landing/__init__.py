"""Layer 3: landing — the vision landing on a pad (thesis §4.2.2 Fig. 4.13, §4.3.4), pure maths.

Imports ``uavgnc.core``, ``uavgnc.nav`` and ``uavgnc.guidance`` only; the companion sub-program that flies it is
``uavgnc.mission.pad_landing``.
"""

from uavgnc.landing.pad_landing import (
    DescentParams,
    MarkerPI,
    MarkerPIParams,
    PadTracker,
    PadTrackerParams,
    TouchdownDetector,
    TouchdownParams,
    descent_setpoint,
    marker_covariance_in_map,
    marker_offset_in_level,
    pad_centre_in_map,
)

__all__ = [
    "DescentParams",
    "MarkerPI",
    "MarkerPIParams",
    "PadTracker",
    "PadTrackerParams",
    "TouchdownDetector",
    "TouchdownParams",
    "descent_setpoint",
    "marker_covariance_in_map",
    "marker_offset_in_level",
    "pad_centre_in_map",
]
