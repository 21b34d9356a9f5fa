"""Sensor messages → ROS 2 dictionaries (``sensor_msgs`` and ``px4_msgs/SensorOpticalFlow``); the conventions
are those of ``uavgnc.io.ros2_convert``'s docstring."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from uavgnc.core.frames import flu_to_frd
from uavgnc.core.messages import (
    BatteryState,
    CameraInfo,
    CompressedImage,
    FluidPressure,
    Image,
    Imu,
    MagneticField,
    OpticalFlow,
    PointCloud,
    Range,
)
from uavgnc.io.ros2_fields import RosDict, header, quat_xyzw, xyz

POINT_FIELD_FLOAT32 = 7  # sensor_msgs/PointField.FLOAT32


def _imu(m: Imu) -> RosDict:
    q = m.orientation.tolist()
    has_q = all(map(math.isfinite, q))
    q_cov = [0.0] * 9 if has_q else [-1.0] + [0.0] * 8
    return {
        "header": header(m.t_us, m.frame_id),
        "orientation": quat_xyzw(q if has_q else (1.0, 0.0, 0.0, 0.0)),
        "orientation_covariance": q_cov,
        "angular_velocity": xyz(m.angular_velocity),
        "angular_velocity_covariance": [0.0] * 9,
        "linear_acceleration": xyz(m.linear_acceleration),
        "linear_acceleration_covariance": [0.0] * 9,
    }

def _fluid_pressure(m: FluidPressure) -> RosDict:
    return {"header": header(m.t_us, m.frame_id), "fluid_pressure": float(m.pressure_pa),
            "variance": float(m.variance_pa2)}

def _magnetic_field(m: MagneticField) -> RosDict:
    return {"header": header(m.t_us, m.frame_id), "magnetic_field": xyz(m.field_t),
            "magnetic_field_covariance": [0.0] * 9}

def _range(m: Range) -> RosDict:
    return {
        "header": header(m.t_us, m.frame_id),
        "radiation_type": int(m.radiation_type),
        "field_of_view": float(m.field_of_view_rad),
        "min_range": float(m.min_range_m),
        "max_range": float(m.max_range_m),
        "range": float(m.range_m),
        "variance": 0.0,
    }

def _sensor_optical_flow(m: OpticalFlow) -> RosDict:
    fx, fy = float(m.pixel_flow_rad[0]), float(m.pixel_flow_rad[1])
    has_gyro = bool(np.all(np.isfinite(m.delta_angle_rad)))
    has_distance = math.isfinite(m.distance_m)
    return {
        "timestamp": int(m.t_us),
        "timestamp_sample": int(m.t_us),
        "device_id": 0,
        "pixel_flow": [fx, -fy],  # FLU → FRD: rotations about y flip sign
        "delta_angle": [float(v) for v in flu_to_frd(m.delta_angle_rad)],
        "delta_angle_available": has_gyro,
        "distance_m": float(m.distance_m) if has_distance else math.nan,
        "distance_available": has_distance,
        "integration_timespan_us": int(m.integration_timespan_us),
        "quality": int(m.quality),
        "error_count": 0,
        "max_flow_rate": math.nan,
        "min_ground_distance": math.nan,
        "max_ground_distance": math.nan,
        "mode": 0,
    }

# sensor_msgs/BatteryState constants
POWER_SUPPLY_STATUS_DISCHARGING, POWER_SUPPLY_STATUS_NOT_CHARGING = 2, 3
POWER_SUPPLY_HEALTH_GOOD, POWER_SUPPLY_HEALTH_DEAD = 1, 3
POWER_SUPPLY_TECHNOLOGY_LIPO = 3

def _battery_state(m: BatteryState) -> RosDict:
    # current: ROS counts it negative when discharging; the cells of the model share the voltage equally
    # (temperatures unknown: NaN per cell); power_w has no field (lossy)
    n = int(m.n_cells)
    return {
        "header": header(m.t_us, m.frame_id),
        "voltage": float(m.voltage_v),
        "temperature": float(m.temperature_c),
        "current": -float(m.current_a),
        "charge": float(m.charge_ah),
        "capacity": float(m.capacity_ah),
        "design_capacity": float(m.capacity_ah),
        "percentage": float(m.percentage),
        "power_supply_status": POWER_SUPPLY_STATUS_DISCHARGING if m.current_a > 0 else POWER_SUPPLY_STATUS_NOT_CHARGING,
        "power_supply_health": POWER_SUPPLY_HEALTH_DEAD if m.empty else POWER_SUPPLY_HEALTH_GOOD,
        "power_supply_technology": POWER_SUPPLY_TECHNOLOGY_LIPO,
        "present": True,
        "cell_voltage": [float(m.voltage_v) / n] * n if n > 0 else [],
        "cell_temperature": [math.nan] * n,
        "location": "",
        "serial_number": "",
    }

_IMAGE_DTYPES = {"rgb8": (np.uint8, 3), "mono8": (np.uint8, 1), "32FC1": (np.float32, 1)}

def _image(m: Image) -> RosDict:
    if m.encoding not in _IMAGE_DTYPES:
        raise ValueError(f"Image.encoding must be one of {', '.join(_IMAGE_DTYPES)}, got {m.encoding!r}")
    dtype, channels = _IMAGE_DTYPES[m.encoding]
    data = np.ascontiguousarray(m.data, dtype=np.dtype(dtype).newbyteorder("<"))
    return {"header": header(m.t_us, m.frame_id), "height": m.height, "width": m.width, "encoding": m.encoding,
            "is_bigendian": 0, "step": m.width * channels * data.itemsize, "data": data.tobytes()}

def _camera_info(m: CameraInfo) -> RosDict:
    P = np.hstack([m.K, np.zeros((3, 1))])
    return {
        "header": header(m.t_us, m.frame_id), "height": int(m.height), "width": int(m.width),
        "distortion_model": m.distortion_model, "d": [float(v) for v in m.D],
        "k": [float(v) for v in m.K.reshape(9)], "r": [float(v) for v in np.eye(3).reshape(9)],
        "p": [float(v) for v in P.reshape(12)], "binning_x": 0, "binning_y": 0,
        "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
    }

def _point_cloud(m: PointCloud) -> RosDict:
    pts = np.ascontiguousarray(m.points, dtype="<f4")
    n = int(pts.shape[0])
    fields = [{"name": c, "offset": 4 * i, "datatype": POINT_FIELD_FLOAT32, "count": 1} for i, c in enumerate("xyz")]
    return {"header": header(m.t_us, m.frame_id), "height": 1, "width": n, "fields": fields, "is_bigendian": False,
            "point_step": 12, "row_step": 12 * n, "data": pts.tobytes(), "is_dense": bool(np.isfinite(pts).all())}

def _compressed_image(m: CompressedImage) -> RosDict:
    return {"header": header(m.t_us, m.frame_id), "format": m.format, "data": bytes(m.data)}


#: sensor message class → (ROS 2 datatype, converter)
SENSOR_CONVERTERS: dict[type, tuple[str, Callable[[Any], RosDict]]] = {
    Imu: ("sensor_msgs/msg/Imu", _imu),
    FluidPressure: ("sensor_msgs/msg/FluidPressure", _fluid_pressure),
    MagneticField: ("sensor_msgs/msg/MagneticField", _magnetic_field),
    Range: ("sensor_msgs/msg/Range", _range),
    OpticalFlow: ("px4_msgs/msg/SensorOpticalFlow", _sensor_optical_flow),
    Image: ("sensor_msgs/msg/Image", _image),
    CameraInfo: ("sensor_msgs/msg/CameraInfo", _camera_info),
    PointCloud: ("sensor_msgs/msg/PointCloud2", _point_cloud),
    CompressedImage: ("sensor_msgs/msg/CompressedImage", _compressed_image),
    BatteryState: ("sensor_msgs/msg/BatteryState", _battery_state),
}
