"""Typed messages of the in-process bus, each mapping one-to-one to a ROS 2 message type.

Messages are small frozen dataclasses with an integer microsecond stamp ``t_us`` (PX4 style) and SI units.
``ROS_TYPE`` names the ROS 2 type a message is logged as (see ``uavgnc.io.ros2``). Frames follow
DESIGN.md: world ENU (``map``/``odom``), body FLU (``base_link``). Array fields are read-only copies.

A NaN in a set-point field means "not controlled", as in PX4's ``TrajectorySetpoint``.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavgnc.core.rotations import IDENTITY_QUAT, quat_rotate

Array = NDArray[np.float64]
_NAN3 = (math.nan, math.nan, math.nan)


def _ro(a: ArrayLike, n: int | None = None) -> Array:
    out = np.array(a, dtype=float)  # always a copy: messages never alias their producer's buffers
    if n is not None and out.shape != (n,):
        out = out.reshape(n)
    out.setflags(write=False)
    return out


class Message:
    """Base of every bus message; subclasses are frozen dataclasses with a ``t_us`` field."""

    ROS_TYPE: ClassVar[str] = ""
    t_us: int


@dataclass(frozen=True, eq=False)
class Odometry(Message):
    """Pose and twist of ``child_frame_id`` in ``frame_id`` (nav_msgs/Odometry).

    position [m] and orientation (w, x, y, z) in ``frame_id``; linear [m/s] and angular [rad/s] velocity
    in ``child_frame_id`` (the body), as ROS does. ``velocity_world`` gives the linear velocity in
    ``frame_id``.
    """

    ROS_TYPE: ClassVar[str] = "nav_msgs/msg/Odometry"
    t_us: int
    position: Array
    orientation: Array
    linear_velocity_body: Array
    angular_velocity_body: Array
    frame_id: str = "map"
    child_frame_id: str = "base_link"
    pose_covariance: Array | None = None  # 6 × 6 (x, y, z, rot x, rot y, rot z) as ROS; None = unknown
    twist_covariance: Array | None = None  # 6 × 6 in the child frame; None = unknown

    def __post_init__(self) -> None:
        if self.pose_covariance is not None:
            object.__setattr__(self, "pose_covariance", _ro(self.pose_covariance).reshape(6, 6))
        if self.twist_covariance is not None:
            object.__setattr__(self, "twist_covariance", _ro(self.twist_covariance).reshape(6, 6))
        object.__setattr__(self, "position", _ro(self.position, 3))
        object.__setattr__(self, "orientation", _ro(self.orientation, 4))
        object.__setattr__(self, "linear_velocity_body", _ro(self.linear_velocity_body, 3))
        object.__setattr__(self, "angular_velocity_body", _ro(self.angular_velocity_body, 3))

    @classmethod
    def from_state(cls, t_us: int, state: ArrayLike, frame_id: str = "map", child_frame_id: str = "base_link",
                   pose_covariance: ArrayLike | None = None) -> Odometry:
        """The odometry of a 13-vector (position, orientation w x y z, body linear and angular velocity) in one
        read-only copy whose views are the fields: the cheap constructor of the control-rate paths (the same
        values as ``Odometry(t_us, state[0:3], state[3:7], state[7:10], state[10:13], ...)``)."""
        buf = np.array(state, dtype=float)
        if buf.shape != (13,):
            raise ValueError(f"Odometry.from_state needs 13 values, got shape {buf.shape}")
        buf.setflags(write=False)
        msg = object.__new__(cls)
        msg.__dict__.update(t_us=t_us, position=buf[0:3], orientation=buf[3:7], linear_velocity_body=buf[7:10],
                            angular_velocity_body=buf[10:13], frame_id=frame_id, child_frame_id=child_frame_id,
                            pose_covariance=None if pose_covariance is None else _ro(pose_covariance).reshape(6, 6),
                            twist_covariance=None)
        return msg

    @property
    def velocity_world(self) -> Array:
        return quat_rotate(self.orientation, self.linear_velocity_body)


@dataclass(frozen=True, eq=False)
class TrajectorySetpoint(Message):
    """Offboard set-point in the world ENU frame (mavros_msgs/PositionTarget; PX4 TrajectorySetpoint).

    position [m], velocity [m/s], acceleration [m/s²] (feed-forward), yaw [rad] and yaw rate [rad/s];
    NaN means "not controlled". Position and velocity both given: velocity is a feed-forward.
    """

    ROS_TYPE: ClassVar[str] = "mavros_msgs/msg/PositionTarget"
    t_us: int
    position: Array = field(default_factory=lambda: np.array(_NAN3))
    velocity: Array = field(default_factory=lambda: np.array(_NAN3))
    acceleration: Array = field(default_factory=lambda: np.array(_NAN3))
    yaw: float = math.nan
    yaw_rate: float = math.nan

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _ro(self.position, 3))
        object.__setattr__(self, "velocity", _ro(self.velocity, 3))
        object.__setattr__(self, "acceleration", _ro(self.acceleration, 3))


@dataclass(frozen=True, eq=False)
class AttitudeSetpoint(Message):
    """Attitude set-point from the position controller (mavros_msgs/AttitudeTarget).

    ``orientation`` q_0 (w, x, y, z) of the body in ENU (eq. D.9), ``body_rate`` feed-forward [rad/s] (FLU),
    ``thrust_n`` the collective thrust [N] along the body z axis and ``thrust_normalized`` ∈ [0, 1].
    """

    ROS_TYPE: ClassVar[str] = "mavros_msgs/msg/AttitudeTarget"
    t_us: int
    orientation: Array
    body_rate: Array
    thrust_n: float
    thrust_normalized: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "orientation", _ro(self.orientation, 4))
        object.__setattr__(self, "body_rate", _ro(self.body_rate, 3))


@dataclass(frozen=True, eq=False)
class RateSetpoint(Message):
    """Body-rate set-point ω_0 [rad/s] (FLU) and torque demand [N·m] (px4_msgs/VehicleRatesSetpoint)."""

    ROS_TYPE: ClassVar[str] = "px4_msgs/msg/VehicleRatesSetpoint"
    t_us: int
    body_rate: Array
    torque_nm: Array
    thrust_n: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "body_rate", _ro(self.body_rate, 3))
        object.__setattr__(self, "torque_nm", _ro(self.torque_nm, 3))


@dataclass(frozen=True, eq=False)
class MotorCommands(Message):
    """Per-rotor commands, normalised thrust ∈ [0, 1] of each rotor's maximum (px4_msgs/ActuatorMotors)."""

    ROS_TYPE: ClassVar[str] = "px4_msgs/msg/ActuatorMotors"
    t_us: int
    control: Array

    def __post_init__(self) -> None:
        object.__setattr__(self, "control", _ro(self.control))


@dataclass(frozen=True, eq=False)
class TransformStamped(Message):
    """One TF edge: pose of ``child_frame_id`` in ``frame_id`` (geometry_msgs/TransformStamped)."""

    ROS_TYPE: ClassVar[str] = "geometry_msgs/msg/TransformStamped"
    t_us: int
    frame_id: str
    child_frame_id: str
    translation: Array
    rotation: Array = field(default_factory=lambda: IDENTITY_QUAT.copy())

    def __post_init__(self) -> None:
        object.__setattr__(self, "translation", _ro(self.translation, 3))
        object.__setattr__(self, "rotation", _ro(self.rotation, 4))


@dataclass(frozen=True, eq=False)
class TFMessage(Message):
    """A set of TF edges published together (tf2_msgs/TFMessage)."""

    ROS_TYPE: ClassVar[str] = "tf2_msgs/msg/TFMessage"
    t_us: int
    transforms: tuple[TransformStamped, ...]


class CommandKind(enum.Enum):
    """Commander requests (the MAVLink MAV_CMD subset the companion uses)."""

    ARM = "arm"
    DISARM = "disarm"
    TAKEOFF = "takeoff"  # param: altitude above the take-off point [m]
    LAND = "land"
    HOLD = "hold"
    OFFBOARD = "offboard"


@dataclass(frozen=True, eq=False)
class VehicleCommand(Message):
    """A request to the commander (px4_msgs/VehicleCommand); ``param`` meaning depends on ``kind``."""

    ROS_TYPE: ClassVar[str] = "px4_msgs/msg/VehicleCommand"
    t_us: int
    kind: CommandKind
    param: float = math.nan


class FlightMode(enum.Enum):
    """Commander states."""

    DISARMED = "disarmed"
    ARMED = "armed"  # on the ground, motors idling
    TAKEOFF = "takeoff"
    HOLD = "hold"
    OFFBOARD = "offboard"
    LAND = "land"


@dataclass(frozen=True, eq=False)
class VehicleStatus(Message):
    """Commander state: mode, arming, landed, failsafe, reason text (uavgnc_msgs/VehicleStatus: px4_msgs/VehicleStatus
    has no mode name or reason)."""

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/VehicleStatus"
    t_us: int
    mode: FlightMode
    armed: bool
    landed: bool
    failsafe: bool
    reason: str = ""


@dataclass(frozen=True, eq=False)
class ContactEvent(Message):
    """A collision seen by the simulator (ground truth, for the referee and metrics only).

    ``crash`` is True for contacts with obstacles or nets; ``other`` names the touched geom.
    """

    ROS_TYPE: ClassVar[str] = "uavgnc_msgs/msg/ContactEvent"
    t_us: int
    other: str
    crash: bool
    speed_m_s: float


# --- sensor messages (issue 3) ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Imu(Message):
    """Specific force [m/s²] and angular rate [rad/s] in the IMU frame, FLU (sensor_msgs/Imu).

    ``orientation`` is all-NaN when the sensor gives none (ROS: covariance[0] = -1).
    """

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/Imu"
    t_us: int
    angular_velocity: Array
    linear_acceleration: Array
    frame_id: str = "imu_link"
    orientation: Array = field(default_factory=lambda: np.full(4, math.nan))

    def __post_init__(self) -> None:
        object.__setattr__(self, "angular_velocity", _ro(self.angular_velocity, 3))
        object.__setattr__(self, "linear_acceleration", _ro(self.linear_acceleration, 3))
        object.__setattr__(self, "orientation", _ro(self.orientation, 4))


@dataclass(frozen=True, eq=False)
class FluidPressure(Message):
    """Static pressure [Pa] of a barometer, with its variance [Pa²] (sensor_msgs/FluidPressure)."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/FluidPressure"
    t_us: int
    pressure_pa: float
    variance_pa2: float = 0.0
    frame_id: str = "baro_link"


@dataclass(frozen=True, eq=False)
class MagneticField(Message):
    """Magnetic field [T] in the sensor frame, FLU (sensor_msgs/MagneticField)."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/MagneticField"
    t_us: int
    field_t: Array
    frame_id: str = "mag_link"

    def __post_init__(self) -> None:
        object.__setattr__(self, "field_t", _ro(self.field_t, 3))


class RadiationType(enum.IntEnum):
    ULTRASOUND = 0
    INFRARED = 1  # ROS has no "laser": Lidar-Lite and TeraRanger Evo are infrared/laser time-of-flight


@dataclass(frozen=True, eq=False)
class Range(Message):
    """One range reading [m] along the sensor's +x axis (sensor_msgs/Range).

    ``range_m`` is +inf when nothing is within ``max_range_m`` and -inf below ``min_range_m`` (REP-117).
    """

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/Range"
    t_us: int
    range_m: float
    min_range_m: float
    max_range_m: float
    field_of_view_rad: float
    frame_id: str
    radiation_type: RadiationType = RadiationType.INFRARED


@dataclass(frozen=True, eq=False)
class OpticalFlow(Message):
    """Integrated optical flow of a downward sensor (px4_msgs/SensorOpticalFlow; thesis eq. A.12–A.14).

    ``pixel_flow_rad``: flow about the sensor x/y axes integrated over ``integration_timespan_us`` [rad];
    ``delta_angle_rad``: gyro rotation over the same span [rad]; ``distance_m``: range to the ground if the
    sensor has one (NaN otherwise); ``quality`` 0 (bad) … 255 (best).
    """

    ROS_TYPE: ClassVar[str] = "px4_msgs/msg/SensorOpticalFlow"
    t_us: int
    pixel_flow_rad: Array
    delta_angle_rad: Array
    integration_timespan_us: int
    quality: int
    distance_m: float = math.nan
    frame_id: str = "flow_link"

    def __post_init__(self) -> None:
        object.__setattr__(self, "pixel_flow_rad", _ro(self.pixel_flow_rad, 2))
        object.__setattr__(self, "delta_angle_rad", _ro(self.delta_angle_rad, 3))


@dataclass(frozen=True, eq=False)
class Image(Message):
    """A camera frame (sensor_msgs/Image): ``data`` is (height, width, 3) uint8 for ``rgb8``, (height, width)
    uint8 for ``mono8``, (height, width) float32 metres for ``32FC1`` depth. Frame: the camera optical frame."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/Image"
    t_us: int
    data: NDArray[np.generic]
    encoding: str
    frame_id: str

    def __post_init__(self) -> None:
        img = np.array(self.data)
        img.setflags(write=False)
        object.__setattr__(self, "data", img)

    @property
    def height(self) -> int:
        return int(self.data.shape[0])

    @property
    def width(self) -> int:
        return int(self.data.shape[1])


@dataclass(frozen=True, eq=False)
class CameraInfo(Message):
    """Pinhole intrinsics K (3×3, pixels) and plumb-bob distortion (k1, k2, p1, p2, k3) of a camera
    (sensor_msgs/CameraInfo; thesis App. B eq. B.18–B.25)."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/CameraInfo"
    t_us: int
    width: int
    height: int
    K: Array
    D: Array
    frame_id: str
    distortion_model: str = "plumb_bob"

    def __post_init__(self) -> None:
        object.__setattr__(self, "K", _ro(self.K).reshape(3, 3))
        object.__setattr__(self, "D", _ro(self.D))


@dataclass(frozen=True, eq=False)
class PointCloud(Message):
    """3-D points [m] (N × 3, float32) in ``frame_id`` (sensor_msgs/PointCloud2 with x, y, z fields)."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/PointCloud2"
    t_us: int
    points: NDArray[np.float32]
    frame_id: str

    def __post_init__(self) -> None:
        pts = np.array(self.points, dtype=np.float32).reshape(-1, 3)
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)


@dataclass(frozen=True, eq=False)
class CompressedImage(Message):
    """An encoded camera frame (sensor_msgs/CompressedImage): ``format`` "jpeg" or "png", ``data`` the file
    bytes. Frame: the camera optical frame. Logs carry these instead of raw ``Image`` frames."""

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/CompressedImage"
    t_us: int
    format: str
    data: bytes
    frame_id: str


# --- power (battery) -------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class BatteryState(Message):
    """State of the flight battery (sensor_msgs/BatteryState; the pack model is ``uavgnc.sim.battery``).

    ``voltage_v``: loaded pack voltage [V]; ``current_a``: discharge current [A], positive out of the pack (as
    PX4's battery_status; ROS writes it negated); ``charge_ah`` / ``capacity_ah``: remaining / rated charge
    [Ah]; ``percentage``: remaining charge 0…1; ``power_w``: electric power delivered [W] (no ROS field);
    ``n_cells``: cells in series; ``empty``: the pack is exhausted and the motors are cut (ROS health DEAD).
    """

    ROS_TYPE: ClassVar[str] = "sensor_msgs/msg/BatteryState"
    t_us: int
    voltage_v: float
    current_a: float
    charge_ah: float
    capacity_ah: float
    percentage: float
    power_w: float = math.nan
    n_cells: int = 0
    empty: bool = False
    temperature_c: float = math.nan
    frame_id: str = "base_link"
