"""The flight controller's estimator for a run: ground truth, or EKF2 on the simulated sensors (Appendix A).

EKF2 gets what PX4 gets on the thesis' drones (§4.2.1, §4.4.2): the IMU, the companion's visual odometry
(position, velocity and yaw), the downward range finder and the optical flow where the vehicle has them, and
barometer + magnetometer on the small vehicles. Height source: the range finder on ROG-2/ROG-3, vision on
ROG-1 (no downward range finder), the barometer on ANT-X/CARRIER-1.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from uavgnc.fcu.estimator.ekf2_params import Ekf2Params, MagMode
from uavgnc.harness.sensing import SensorRig
from uavgnc.sim.sensors.suite import SensorTopics

if TYPE_CHECKING:
    from uavgnc.fcu.estimator.ekf2 import Ekf2

#: Sensor topics the flight controller's estimator subscribes to (the rest is for the companion).
FCU_SENSOR_TOPICS = (SensorTopics.IMU, SensorTopics.BARO, SensorTopics.MAG, SensorTopics.VO,
                     SensorTopics.ALTIMETER, SensorTopics.FLOW)

ESTIMATORS = ("ground-truth", "ekf2")


HEIGHT_SOURCES = ("range", "ev", "baro")


def ekf2_for(rig: SensorRig, height_source: str | None = None, range_fallback: bool = True) -> Ekf2:
    """An EKF2 configured for the sensors of ``rig`` (height source, magnetometer use, range offset).

    ``height_source`` overrides the vehicle's default: the LDC 2021 drone kept the altimeter out of EKF2 (vision
    height, ``"ev"``) and used it in the companion's localization instead (§4.3.7). ``range_fallback=False``
    keeps the range finder from holding the height when vision heights stop (when the companion already
    compensates the VO with the altimeter, §4.4.2, the raw range would make the height jump over boxes)."""
    config = rig.suite.config
    if height_source is not None:
        if height_source not in HEIGHT_SOURCES:
            raise ValueError(f"unknown EKF2 height source {height_source!r}; choose one of {', '.join(HEIGHT_SOURCES)}")
        height = height_source
    elif config.altimeter is not None:
        height = "range"
    elif config.vo is not None:
        height = "ev"
    else:
        height = "baro"
    mag = MagMode.HEADING if config.mag is not None else MagMode.NONE
    params = Ekf2Params(mag_mode=mag, range_offset_m=float(rig.suite.altimeter_mount[2]),
                        height_fallback_s=Ekf2Params.height_fallback_s if range_fallback else math.inf)
    from uavgnc.fcu.estimator.ekf2 import Ekf2  # numba kernels: loaded only by runs that fly on EKF2 (start-up)

    return Ekf2(params, height_source=height)
