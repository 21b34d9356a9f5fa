"""The flight controller's estimator for a run: ground truth, or EKF2 on the simulated sensors (Appendix A).

EKF2 gets what PX4 gets on the thesis' drones (§4.2.1, §4.4.2): the IMU, the companion's visual odometry
(position, velocity and yaw), the downward range finder and the optical flow where the vehicle has them, and
barometer + magnetometer on the small vehicles. Height source: the range finder on ROG-2/ROG-3, vision on
ROG-1 (no downward range finder), the barometer on ANT-X/CARRIER-1.

Only the sources the vehicle carries are enabled (``Ekf2Params.use_*``; no simulated vehicle has GPS), so the
fusion horizon is the largest delay among them, not GPS's 110 ms. The simulated sensors stamp their messages
at capture and deliver them ``latency_s`` later (``sim.sensors.suite``): the PX4 delays (``EKF2_*_DELAY``,
stamp minus time of validity) keep their values, and the VO's delivery latency becomes
``Ekf2Params.ev_latency_ms``, which sizes the horizon so that vision is fused at its own time.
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


def default_height_source(rig: SensorRig) -> str:
    """The vehicle's EKF2 height source: the downward range finder, else vision, else the barometer."""
    config = rig.suite.config
    if config.altimeter is not None:
        return "range"
    if config.vo is not None:
        return "ev"
    return "baro"


def ekf2_params_for(rig: SensorRig, height_source: str, range_fallback: bool = True,
                    vision_extra_latency_s: float = 0.0) -> Ekf2Params:
    """EKF2 parameters for the sensors of ``rig``: the sources it carries enabled, the others (GPS) not; the
    magnetometer mode; the range-finder offset; and as the vision arrival latency the VO's ``latency_s`` plus
    ``vision_extra_latency_s`` [s] (what the VO waits on its way beyond that, e.g. the companion's step)."""
    if height_source not in HEIGHT_SOURCES:
        raise ValueError(f"unknown EKF2 height source {height_source!r}; choose one of {', '.join(HEIGHT_SOURCES)}")
    if not (isinstance(vision_extra_latency_s, (int, float)) and math.isfinite(vision_extra_latency_s)
            and vision_extra_latency_s >= 0.0):
        raise ValueError(f"ekf2_params_for: vision_extra_latency_s must be a finite number >= 0 [s], "
                         f"got {vision_extra_latency_s!r}")
    config = rig.suite.config
    ev_latency_s = config.vo.latency_s + vision_extra_latency_s if config.vo is not None else 0.0
    return Ekf2Params(
        use_gps=False,
        use_baro=config.baro is not None or height_source == "baro",
        use_range=config.altimeter is not None or height_source == "range",
        use_flow=config.flow is not None,
        use_ev=config.vo is not None or height_source == "ev",
        ev_latency_ms=ev_latency_s * 1000.0,
        mag_mode=MagMode.HEADING if config.mag is not None else MagMode.NONE,
        range_offset_m=float(rig.suite.altimeter_mount[2]),
        height_fallback_s=Ekf2Params.height_fallback_s if range_fallback else math.inf)


def ekf2_for(rig: SensorRig, height_source: str | None = None, range_fallback: bool = True,
             vision_extra_latency_s: float = 0.0) -> Ekf2:
    """An EKF2 configured for the sensors of ``rig`` (``ekf2_params_for``).

    ``height_source`` overrides the vehicle's default: the LDC 2021 drone kept the altimeter out of EKF2 (vision
    height, ``"ev"``) and used it in the companion's localization instead (§4.3.7). ``range_fallback=False``
    keeps the range finder from holding the height when vision heights stop (when the companion already
    compensates the VO with the altimeter, §4.4.2, the raw range would make the height jump over boxes).
    ``vision_extra_latency_s``: how much longer than the VO's own latency vision takes to reach EKF2 [s] (the
    companion's step period when the companion forwards the VO)."""
    height = default_height_source(rig) if height_source is None else height_source
    params = ekf2_params_for(rig, height, range_fallback, vision_extra_latency_s)
    from uavgnc.fcu.estimator.ekf2 import Ekf2  # numba kernels: loaded only by runs that fly on EKF2 (start-up)

    return Ekf2(params, height_source=height)
