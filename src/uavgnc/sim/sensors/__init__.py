"""Simulated non-camera sensors (issue 3): IMU, barometer, magnetometer, visual odometry, range finders and
optical flow, each at its own rate and latency, with noise from an injected ``numpy.random.Generator``.

``noise`` holds the pure noise processes (white, random walk, Gauss–Markov, the VO error model of thesis
eq. 3.45–3.47); ``imu``, ``vo``, ``rangefinder``, ``flow`` the sensor models; ``suite`` the per-vehicle
``SensorSuite`` that samples a ``SimEngine`` and returns the messages due.
"""

from uavgnc.sim.sensors.flow import OpticalFlowParams, OpticalFlowSensor, flow_rate
from uavgnc.sim.sensors.imu import (
    Barometer,
    BarometerParams,
    ImuNoise,
    ImuParams,
    ImuSensor,
    Magnetometer,
    MagnetometerParams,
    isa_pressure,
    specific_force,
)
from uavgnc.sim.sensors.noise import GaussMarkov, RandomWalk, VoErrorProcess
from uavgnc.sim.sensors.rangefinder import (
    EVO_60M,
    Rangefinder,
    RangefinderParams,
    RangeTower,
    RangeTowerParams,
    RayCaster,
)
from uavgnc.sim.sensors.suite import SensorConfig, SensorSuite, SensorTopics, vehicle_sensor_config
from uavgnc.sim.sensors.vo import LDC_BLACK_WALL, BoxZone, VisualOdometry, VoParams, WallZone

__all__ = [
    "EVO_60M",
    "LDC_BLACK_WALL",
    "Barometer",
    "BarometerParams",
    "BoxZone",
    "GaussMarkov",
    "ImuNoise",
    "ImuParams",
    "ImuSensor",
    "Magnetometer",
    "MagnetometerParams",
    "OpticalFlowParams",
    "OpticalFlowSensor",
    "RandomWalk",
    "RangeTower",
    "RangeTowerParams",
    "Rangefinder",
    "RangefinderParams",
    "RayCaster",
    "SensorConfig",
    "SensorSuite",
    "SensorTopics",
    "VisualOdometry",
    "VoErrorProcess",
    "VoParams",
    "WallZone",
    "flow_rate",
    "isa_pressure",
    "specific_force",
    "vehicle_sensor_config",
]
