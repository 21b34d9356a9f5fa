"""Direct CDR encoders of the bus messages logged at the control and sensor rates (issue 13): message → payload in a few
``struct`` calls, without the ROS 2 field mapping of ``io.ros2_convert`` and the schema-compiled encoder of
``io.cdr_encoder`` that every other type goes through (≈ 3× less time a message).

Each encoder writes exactly the bytes of ``compile_encoder(datatype, msgdef(datatype))(to_ros2(m)[1])``: the same
ROS 2 mapping (quaternions as x y z w, FLU → FRD body rates of px4_msgs, the NaN padding of ``ActuatorMotors``,
an IMU without orientation as the identity with covariance[0] = −1) and the same XCDR1 layout (4-byte
encapsulation header, each primitive aligned to its size from the end of it). ``tests/io/test_cdr_fast.py``
checks them byte for byte against that path on random messages, NaN and empty cases included.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from typing import Any

from uavgnc.core.messages import Imu, MotorCommands, Odometry, Range, RateSetpoint, TFMessage, VehicleStatus
from uavgnc.io.cdr_encoder import align, string_bytes, write_string
from uavgnc.io.ros2_convert import ACTUATOR_MOTORS_NUM_CONTROLS

_ENCAPSULATION = b"\x00\x01\x00\x00"
_NAN3 = (math.nan, math.nan, math.nan)
_ZERO9 = (0.0,) * 9
_ZERO36 = (0.0,) * 36
_NO_ORIENTATION = (0.0, 0.0, 0.0, 1.0, -1.0, *(0.0,) * 8)  # identity (x y z w) and covariance[0] = −1 (ROS)
_PACK_MOTORS = struct.Struct(f"<QQH2x{ACTUATOR_MOTORS_NUM_CONTROLS}f").pack
_PACK_RATES = struct.Struct("<Qfff3f?").pack
_PACK_STAMP = struct.Struct("<iI").pack
_PACK_IMU = struct.Struct("<4d9d3d9d3d9d").pack
_PACK_ODOMETRY = struct.Struct("<3d4d36d3d3d36d").pack
_PACK_TRANSFORM = struct.Struct("<3d4d").pack
_PACK_COUNT = struct.Struct("<I").pack
_PACK_RANGE = struct.Struct("<5f").pack
_PACK_FLAGS = struct.Struct("<???").pack


def _header(b: bytearray, t_us: int, frame_id: str) -> None:
    """``std_msgs/Header``: stamp (sec, nanosec) and frame id."""
    sec, usec = divmod(int(t_us), 1_000_000)
    align(b, 4)
    b += _PACK_STAMP(sec, usec * 1000)
    b += string_bytes(frame_id)  # 4-aligned after the stamp


def _covariance(c: Any) -> list[float] | tuple[float, ...]:
    return _ZERO36 if c is None else c.reshape(36).tolist()


def motors_payload(m: MotorCommands) -> bytes:
    """``px4_msgs/ActuatorMotors``: timestamp = timestamp_sample = t_us, controls padded with NaN to 12."""
    control = m.control.tolist()
    n = len(control)
    if n > ACTUATOR_MOTORS_NUM_CONTROLS:
        raise ValueError(f"px4_msgs/ActuatorMotors holds {ACTUATOR_MOTORS_NUM_CONTROLS} motors, got {n}")
    t = int(m.t_us)
    return _ENCAPSULATION + _PACK_MOTORS(t, t, 0, *control, *(math.nan,) * (ACTUATOR_MOTORS_NUM_CONTROLS - n))


def rates_payload(m: RateSetpoint) -> bytes:
    """``px4_msgs/VehicleRatesSetpoint``: FRD body rates, thrust unknown (NaN), no integral reset."""
    roll, pitch, yaw = m.body_rate.tolist()
    return _ENCAPSULATION + _PACK_RATES(int(m.t_us), roll, -pitch, -yaw, *_NAN3, False)


def imu_payload(m: Imu) -> bytes:
    """``sensor_msgs/Imu`` with zero (unknown) rate and acceleration covariances."""
    b = bytearray(_ENCAPSULATION)
    _header(b, m.t_us, m.frame_id)
    align(b, 8)
    w, x, y, z = q = m.orientation.tolist()
    orientation = (x, y, z, w, *_ZERO9) if all(map(math.isfinite, q)) else _NO_ORIENTATION
    b += _PACK_IMU(*orientation, *m.angular_velocity.tolist(), *_ZERO9, *m.linear_acceleration.tolist(), *_ZERO9)
    return bytes(b)


def odometry_payload(m: Odometry) -> bytes:
    """``nav_msgs/Odometry``: pose and twist with their row-major covariances (zeros when unknown)."""
    b = bytearray(_ENCAPSULATION)
    _header(b, m.t_us, m.frame_id)
    write_string(b, m.child_frame_id)
    align(b, 8)
    w, x, y, z = m.orientation.tolist()
    b += _PACK_ODOMETRY(*m.position.tolist(), x, y, z, w, *_covariance(m.pose_covariance),
                        *m.linear_velocity_body.tolist(), *m.angular_velocity_body.tolist(),
                        *_covariance(m.twist_covariance))
    return bytes(b)


def tf_payload(m: TFMessage) -> bytes:
    """``tf2_msgs/TFMessage``: its ``geometry_msgs/TransformStamped`` edges."""
    b = bytearray(_ENCAPSULATION)
    b += _PACK_COUNT(len(m.transforms))
    for edge in m.transforms:
        _header(b, edge.t_us, edge.frame_id)
        write_string(b, edge.child_frame_id)
        align(b, 8)
        w, x, y, z = edge.rotation.tolist()
        b += _PACK_TRANSFORM(*edge.translation.tolist(), x, y, z, w)
    return bytes(b)


def range_payload(m: Range) -> bytes:
    """``sensor_msgs/Range`` with variance 0 (unknown)."""
    b = bytearray(_ENCAPSULATION)
    _header(b, m.t_us, m.frame_id)
    b.append(int(m.radiation_type))  # uint8, right after the frame id
    align(b, 4)
    b += _PACK_RANGE(m.field_of_view_rad, m.min_range_m, m.max_range_m, m.range_m, 0.0)
    return bytes(b)


def status_payload(m: VehicleStatus) -> bytes:
    """``uavgnc_msgs/VehicleStatus``: mode, armed / landed / failsafe flags and the reason."""
    b = bytearray(_ENCAPSULATION)
    _header(b, m.t_us, "")
    write_string(b, m.mode.value)
    b += _PACK_FLAGS(bool(m.armed), bool(m.landed), bool(m.failsafe))
    write_string(b, m.reason)
    return bytes(b)


#: message type → (ROS 2 datatype, direct encoder)
FAST_ENCODERS: dict[type, tuple[str, Callable[[Any], bytes]]] = {
    MotorCommands: (MotorCommands.ROS_TYPE, motors_payload),
    RateSetpoint: (RateSetpoint.ROS_TYPE, rates_payload),
    Imu: (Imu.ROS_TYPE, imu_payload),
    Odometry: (Odometry.ROS_TYPE, odometry_payload),
    TFMessage: (TFMessage.ROS_TYPE, tf_payload),
    Range: (Range.ROS_TYPE, range_payload),
    VehicleStatus: (VehicleStatus.ROS_TYPE, status_payload),
}
