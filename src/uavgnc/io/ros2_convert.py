"""Bus messages (``uavgnc.core.messages``) → ROS 2 message dictionaries for MCAP logging.

This module converts the control, status and TF messages and holds the registry; the sensor and detection
converters are in ``ros2_convert_sensors`` and ``ros2_convert_detections``, the shared field builders in
``ros2_fields``.

``to_ros2(message)`` returns ``(datatype, dict)`` where ``datatype`` names a schema of
:data:`uavgnc.io.ros2_msgdefs.MSGDEFS` and the dict holds plain Python values (lists, floats, ints) that
``mcap_ros2`` encodes to CDR. Conventions:

- ``t_us`` → ``header.stamp`` as ``(sec, nanosec)``; px4_msgs ``timestamp`` fields stay in µs.
- Quaternions (w, x, y, z) → ``{x, y, z, w}``.
- mavros types (``PositionTarget``, ``AttitudeTarget``) carry ROS-side values, ENU/FLU, as a node feeding
  ``/mavros/setpoint_raw/*`` would publish them: mavros converts to NED/FRD itself. ``coordinate_frame``
  is ``FRAME_LOCAL_NED`` (1), which mavros interprets as the local ENU frame on the ROS side. A NaN
  component sets its ``IGNORE_*`` bit of ``type_mask`` and is written as 0.
- px4_msgs types carry PX4-side values: body rates FRD, ``ActuatorMotors.control`` padded to 12 with NaN
  (NaN = motor stopped), ``SensorOpticalFlow`` flow and delta angle about the FRD axes (y, z negated from
  FLU); its ``max_flow_rate``/``min_ground_distance``/``max_ground_distance`` are NaN (not in the bus message).
- ``Odometry`` covariances are written row-major when present, else zeros (ROS: unknown). ``Imu`` without an
  orientation gets ``orientation_covariance[0] = -1`` (ROS: no estimate); the Imu rate/acceleration,
  ``MagneticField`` and ``Range`` variances are zero (unknown).
- ``Image`` (rgb8, mono8, 32FC1 little-endian), ``CameraInfo`` (R = I, P = [K | 0], no binning or ROI) and
  ``PointCloud`` (unordered PointCloud2 with float32 x, y, z fields) carry their data as raw bytes;
  ``CompressedImage`` its encoded file bytes with ``format`` as given ("jpeg", "png").
- ``BatteryState``: ``current`` negated (ROS: negative when discharging), ``design_capacity`` = ``capacity``,
  ``cell_voltage`` the pack voltage shared equally by ``n_cells``, ``cell_temperature`` NaN, chemistry LIPO,
  health DEAD when ``empty`` else GOOD, status DISCHARGING while current flows; ``power_w`` is not logged.
- Detections (``uavgnc_msgs/*Detection``): 4 × 2 corners → ``corners`` flattened row-major
  (x0, y0, x1, y1, ...); a ``PoseWithCovariance`` → ``has_pose = true`` and ``geometry_msgs/PoseWithCovariance``
  with the 6 × 6 covariance row-major, as given (NaN entries = not estimated). No pose (``pose is None``) →
  ``has_pose = false`` and every pose field NaN (position, orientation x, y, z, w, covariance).
- Enums are written as their string value (``VehicleStatus.mode``) or as the MAVLink command id
  (``VehicleCommand``: ARM/DISARM → COMPONENT_ARM_DISARM with param1 1/0, TAKEOFF → NAV_TAKEOFF, LAND →
  NAV_LAND, HOLD/OFFBOARD → DO_SET_MODE with PX4 custom modes AUTO.LOITER/OFFBOARD; ``param`` → param7).

Lossy fields (the ROS type has no slot for them): ``AttitudeSetpoint.thrust_n`` (only ``thrust_normalized``
is logged); ``RateSetpoint.torque_nm`` and ``thrust_n`` (``thrust_body`` is normalised, so it is written NaN).
``VehicleStatus`` is logged as ``uavgnc_msgs/msg/VehicleStatus``, not its ``ROS_TYPE``
``px4_msgs/msg/VehicleStatus``, whose fields (nav_state, arming_state, ...) do not carry mode strings.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from uavgnc.core.messages import (
    AttitudeSetpoint,
    CommandKind,
    ContactEvent,
    MotorCommands,
    Odometry,
    RateSetpoint,
    TFMessage,
    TrajectorySetpoint,
    TransformStamped,
    VehicleCommand,
    VehicleStatus,
)
from uavgnc.io.ros2_convert_detections import DETECTION_CONVERTERS
from uavgnc.io.ros2_convert_mission import MISSION_CONVERTERS
from uavgnc.io.ros2_convert_sensors import SENSOR_CONVERTERS
from uavgnc.io.ros2_fields import RosDict, covariance, header, quat_xyzw, stamp, xyz

__all__ = ["CONVERTERS", "RosDict", "header", "quat_xyzw", "ros2_datatype", "stamp", "to_ros2", "xyz"]

# mavros_msgs/PositionTarget
FRAME_LOCAL_NED = 1
IGNORE_PX, IGNORE_PY, IGNORE_PZ = 1, 2, 4
IGNORE_VX, IGNORE_VY, IGNORE_VZ = 8, 16, 32
IGNORE_AFX, IGNORE_AFY, IGNORE_AFZ = 64, 128, 256
IGNORE_YAW, IGNORE_YAW_RATE = 1024, 2048
# mavros_msgs/AttitudeTarget
IGNORE_ROLL_RATE, IGNORE_PITCH_RATE, IGNORE_BODY_YAW_RATE = 1, 2, 4
IGNORE_THRUST, IGNORE_ATTITUDE = 64, 128
# px4_msgs/VehicleCommand (MAVLink MAV_CMD ids) and PX4 custom modes for DO_SET_MODE
VEHICLE_CMD_NAV_LAND = 21
VEHICLE_CMD_NAV_TAKEOFF = 22
VEHICLE_CMD_DO_SET_MODE = 176
VEHICLE_CMD_COMPONENT_ARM_DISARM = 400
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1
PX4_CUSTOM_MAIN_MODE_AUTO = 4
PX4_CUSTOM_MAIN_MODE_OFFBOARD = 6
PX4_CUSTOM_SUB_MODE_AUTO_LOITER = 3
ACTUATOR_MOTORS_NUM_CONTROLS = 12

# kind → (command, param1, param2, param3); ``VehicleCommand.param`` goes to param7 (the altitude slot).
_COMMANDS: dict[CommandKind, tuple[int, float, float, float]] = {
    CommandKind.ARM: (VEHICLE_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0, 0.0),
    CommandKind.DISARM: (VEHICLE_CMD_COMPONENT_ARM_DISARM, 0.0, 0.0, 0.0),
    CommandKind.TAKEOFF: (VEHICLE_CMD_NAV_TAKEOFF, math.nan, 0.0, 0.0),
    CommandKind.LAND: (VEHICLE_CMD_NAV_LAND, 0.0, 0.0, 0.0),
    CommandKind.HOLD: (
        VEHICLE_CMD_DO_SET_MODE,
        MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        PX4_CUSTOM_MAIN_MODE_AUTO,
        PX4_CUSTOM_SUB_MODE_AUTO_LOITER,
    ),
    CommandKind.OFFBOARD: (
        VEHICLE_CMD_DO_SET_MODE,
        MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
        PX4_CUSTOM_MAIN_MODE_OFFBOARD,
        0.0,
    ),
}


def _masked(values: np.ndarray, bits: tuple[int, ...]) -> tuple[list[float], int]:
    """NaN components → 0 and their ignore bits set."""
    out, mask = [], 0
    for value, bit in zip(values.tolist(), bits, strict=True):
        if math.isnan(value):
            out.append(0.0)
            mask |= bit
        else:
            out.append(float(value))
    return out, mask


def _odometry(m: Odometry) -> RosDict:
    return {
        "header": header(m.t_us, m.frame_id),
        "child_frame_id": m.child_frame_id,
        "pose": {
            "pose": {"position": xyz(m.position), "orientation": quat_xyzw(m.orientation)},
            "covariance": covariance(m.pose_covariance, 6),
        },
        "twist": {
            "twist": {"linear": xyz(m.linear_velocity_body), "angular": xyz(m.angular_velocity_body)},
            "covariance": covariance(m.twist_covariance, 6),
        },
    }


def _position_target(m: TrajectorySetpoint) -> RosDict:
    pos, mp = _masked(m.position, (IGNORE_PX, IGNORE_PY, IGNORE_PZ))
    vel, mv = _masked(m.velocity, (IGNORE_VX, IGNORE_VY, IGNORE_VZ))
    acc, ma = _masked(m.acceleration, (IGNORE_AFX, IGNORE_AFY, IGNORE_AFZ))
    (yaw, yaw_rate), my = _masked(np.array([m.yaw, m.yaw_rate]), (IGNORE_YAW, IGNORE_YAW_RATE))
    return {
        "header": header(m.t_us, "map"),
        "coordinate_frame": FRAME_LOCAL_NED,
        "type_mask": mp | mv | ma | my,
        "position": xyz(pos),
        "velocity": xyz(vel),
        "acceleration_or_force": xyz(acc),
        "yaw": yaw,
        "yaw_rate": yaw_rate,
    }


def _attitude_target(m: AttitudeSetpoint) -> RosDict:
    rate, mask = _masked(m.body_rate, (IGNORE_ROLL_RATE, IGNORE_PITCH_RATE, IGNORE_BODY_YAW_RATE))
    q = m.orientation.tolist()
    if any(map(math.isnan, q)):
        q, mask = [1.0, 0.0, 0.0, 0.0], mask | IGNORE_ATTITUDE
    thrust = m.thrust_normalized
    if math.isnan(thrust):
        thrust, mask = 0.0, mask | IGNORE_THRUST
    return {
        "header": header(m.t_us, "map"),
        "type_mask": mask,
        "orientation": quat_xyzw(q),
        "body_rate": xyz(rate),
        "thrust": float(thrust),
    }


def _rates_setpoint(m: RateSetpoint) -> RosDict:
    roll, pitch, yaw = m.body_rate.tolist()  # FLU → FRD: y and z negated (frames.flu_to_frd)
    return {
        "timestamp": int(m.t_us),
        "roll": roll,
        "pitch": -pitch,
        "yaw": -yaw,
        # Normalised thrust is unknown here (RateSetpoint carries newtons): NaN, see module docstring.
        "thrust_body": [math.nan, math.nan, math.nan],
        "reset_integral": False,
    }


def _actuator_motors(m: MotorCommands) -> RosDict:
    n = len(m.control)
    if n > ACTUATOR_MOTORS_NUM_CONTROLS:
        raise ValueError(f"px4_msgs/ActuatorMotors holds {ACTUATOR_MOTORS_NUM_CONTROLS} motors, got {n}")
    control = m.control.tolist() + [math.nan] * (ACTUATOR_MOTORS_NUM_CONTROLS - n)
    return {"timestamp": int(m.t_us), "timestamp_sample": int(m.t_us), "reversible_flags": 0, "control": control}


def _transform_stamped(m: TransformStamped) -> RosDict:
    return {
        "header": header(m.t_us, m.frame_id),
        "child_frame_id": m.child_frame_id,
        "transform": {"translation": xyz(m.translation), "rotation": quat_xyzw(m.rotation)},
    }


def _tf_message(m: TFMessage) -> RosDict:
    return {"transforms": [_transform_stamped(t) for t in m.transforms]}


def _vehicle_command(m: VehicleCommand) -> RosDict:
    command, p1, p2, p3 = _COMMANDS[m.kind]
    return {
        "timestamp": int(m.t_us),
        "param1": float(p1),
        "param2": float(p2),
        "param3": float(p3),
        "param4": math.nan,
        "param5": math.nan,
        "param6": math.nan,
        "param7": float(m.param),
        "command": command,
        "target_system": 1,
        "target_component": 1,
        "source_system": 1,
        "source_component": 1,
        "confirmation": 0,
        "from_external": True,
    }


def _vehicle_status(m: VehicleStatus) -> RosDict:
    return {
        "header": header(m.t_us),
        "mode": m.mode.value,
        "armed": bool(m.armed),
        "landed": bool(m.landed),
        "failsafe": bool(m.failsafe),
        "reason": m.reason,
    }


def _contact_event(m: ContactEvent) -> RosDict:
    return {"header": header(m.t_us, "map"), "other": m.other, "crash": bool(m.crash), "speed": float(m.speed_m_s)}



#: message class → (ROS 2 datatype, converter). Datatypes equal ``ROS_TYPE`` except for VehicleStatus.
CONVERTERS: dict[type, tuple[str, Callable[[Any], RosDict]]] = {
    Odometry: ("nav_msgs/msg/Odometry", _odometry),
    TrajectorySetpoint: ("mavros_msgs/msg/PositionTarget", _position_target),
    AttitudeSetpoint: ("mavros_msgs/msg/AttitudeTarget", _attitude_target),
    RateSetpoint: ("px4_msgs/msg/VehicleRatesSetpoint", _rates_setpoint),
    MotorCommands: ("px4_msgs/msg/ActuatorMotors", _actuator_motors),
    TransformStamped: ("geometry_msgs/msg/TransformStamped", _transform_stamped),
    TFMessage: ("tf2_msgs/msg/TFMessage", _tf_message),
    VehicleCommand: ("px4_msgs/msg/VehicleCommand", _vehicle_command),
    # Our own type: px4_msgs/VehicleStatus has no mode string, failsafe reason or landed flag.
    VehicleStatus: ("uavgnc_msgs/msg/VehicleStatus", _vehicle_status),
    ContactEvent: ("uavgnc_msgs/msg/ContactEvent", _contact_event),
    **SENSOR_CONVERTERS,
    **DETECTION_CONVERTERS,
    **MISSION_CONVERTERS,
}


def ros2_datatype(message_type: type) -> str:
    """The ROS 2 datatype a message class is logged as; TypeError names an unknown class."""
    try:
        return CONVERTERS[message_type][0]
    except KeyError:
        raise TypeError(f"no ROS 2 conversion for message type {message_type.__name__}") from None


def to_ros2(message: Any) -> tuple[str, RosDict]:
    """``(datatype, message dict)`` of a bus message; TypeError names an unknown message type."""
    try:
        datatype, convert = CONVERTERS[type(message)]
    except KeyError:
        raise TypeError(f"no ROS 2 conversion for message type {type(message).__name__}") from None
    return datatype, convert(message)
