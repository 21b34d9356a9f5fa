"""ROS 2 ``.msg`` definition texts for MCAP's ``ros2msg`` schema encoding.

Each entry of :data:`MSGDEFS` is the full schema of one logged type, as ``ros2 bag`` writes it: the main
definition, then for every (transitive) dependency a line of 80 ``=``, a line ``MSG: pkg/Type`` and that
type's definition. Field names and types are those of the public definitions:

- ``std_msgs``, ``builtin_interfaces``, ``geometry_msgs``, ``nav_msgs``, ``tf2_msgs``: ros2/common_interfaces
  and ros2/geometry2 (comments shortened);
- ``mavros_msgs/PositionTarget`` and ``AttitudeTarget``: mavlink/mavros (all constants kept);
- ``px4_msgs/ActuatorMotors``, ``VehicleRatesSetpoint``, ``VehicleCommand``: PX4-Autopilot
  ``msg/versioned`` (px4_msgs ≥ 1.16). The field lists are complete; ``VehicleCommand`` keeps only the
  constants uavgnc uses (constants are not serialised, so the CDR layout is unchanged);
- ``sensor_msgs/Imu``, ``FluidPressure``, ``MagneticField``, ``Range``, ``Image``, ``CameraInfo``,
  ``PointCloud2``: ros2/common_interfaces (``Range`` with the ``variance`` field of current ROS 2 releases);
- ``px4_msgs/SensorOpticalFlow``: PX4-Autopilot ``msg/SensorOpticalFlow.msg``;
- ``sensor_msgs/BatteryState``: ros2/common_interfaces (all constants kept, first comment shortened);
- ``sensor_msgs/CompressedImage``: ros2/common_interfaces (comments shortened);
- ``uavgnc_msgs/VehicleStatus`` and ``uavgnc_msgs/ContactEvent``: our own, where no standard type fits;
- ``uavgnc_msgs/MarkerDetection``, ``QrDetection``, ``PoleDetection``, ``TapeSquareDetection``, ``TextReading``:
  our own, for the detections of ``uavgnc.core.detections`` (nested types are standard ``geometry_msgs``).
"""

from __future__ import annotations

import re
from types import MappingProxyType

SEPARATOR = "=" * 80

# Own definition of each type, keyed by "pkg/Type". Field types without a package are resolved in the
# package of the type that uses them, as rosidl does.
_OWN: dict[str, str] = {
    "builtin_interfaces/Time": """\
# Time since the epoch (here: since the start of the simulation).
int32 sec
uint32 nanosec
""",
    "std_msgs/Header": """\
# Standard metadata for higher-level stamped data types.
builtin_interfaces/Time stamp
string frame_id
""",
    "geometry_msgs/Point": """\
float64 x
float64 y
float64 z
""",
    "geometry_msgs/Quaternion": """\
float64 x 0
float64 y 0
float64 z 0
float64 w 1
""",
    "geometry_msgs/Vector3": """\
float64 x
float64 y
float64 z
""",
    "geometry_msgs/Pose": """\
Point position
Quaternion orientation
""",
    "geometry_msgs/PoseWithCovariance": """\
Pose pose
# Row-major 6x6 covariance of (x, y, z, rotation about X, about Y, about Z).
float64[36] covariance
""",
    "geometry_msgs/Twist": """\
Vector3 linear
Vector3 angular
""",
    "geometry_msgs/TwistWithCovariance": """\
Twist twist
# Row-major 6x6 covariance of (x, y, z, rotation about X, about Y, about Z).
float64[36] covariance
""",
    "geometry_msgs/Transform": """\
Vector3 translation
Quaternion rotation
""",
    "geometry_msgs/TransformStamped": """\
# Transform from header.frame_id to child_frame_id at header.stamp.
std_msgs/Header header
string child_frame_id
Transform transform
""",
    "nav_msgs/Odometry": """\
# Pose in header.frame_id; twist in child_frame_id.
std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
""",
    "tf2_msgs/TFMessage": """\
geometry_msgs/TransformStamped[] transforms
""",
    "mavros_msgs/PositionTarget": """\
# Message for SET_POSITION_TARGET_LOCAL_NED

std_msgs/Header header

uint8 coordinate_frame
uint8 FRAME_LOCAL_NED = 1
uint8 FRAME_LOCAL_OFFSET_NED = 7
uint8 FRAME_BODY_NED = 8
uint8 FRAME_BODY_OFFSET_NED = 9

uint16 type_mask
uint16 IGNORE_PX = 1
uint16 IGNORE_PY = 2
uint16 IGNORE_PZ = 4
uint16 IGNORE_VX = 8
uint16 IGNORE_VY = 16
uint16 IGNORE_VZ = 32
uint16 IGNORE_AFX = 64
uint16 IGNORE_AFY = 128
uint16 IGNORE_AFZ = 256
uint16 FORCE = 512
uint16 IGNORE_YAW = 1024
uint16 IGNORE_YAW_RATE = 2048

geometry_msgs/Point position
geometry_msgs/Vector3 velocity
geometry_msgs/Vector3 acceleration_or_force
float32 yaw
float32 yaw_rate
""",
    "mavros_msgs/AttitudeTarget": """\
# Message for SET_ATTITUDE_TARGET

std_msgs/Header header

uint8 type_mask
uint8 IGNORE_ROLL_RATE = 1
uint8 IGNORE_PITCH_RATE = 2
uint8 IGNORE_YAW_RATE = 4
uint8 IGNORE_THRUST = 64
uint8 IGNORE_ATTITUDE = 128

geometry_msgs/Quaternion orientation
geometry_msgs/Vector3 body_rate
float32 thrust
""",
    "px4_msgs/ActuatorMotors": """\
# Motor control message: normalised thrust setpoint for up to 12 motors.

uint32 MESSAGE_VERSION = 0

uint64 timestamp         # [us] Time since system start
uint64 timestamp_sample  # [us] Sampling timestamp of the data this control response is based on

uint16 reversible_flags  # [-] Bitset indicating which motors are configured to be reversible

uint8 ACTUATOR_FUNCTION_MOTOR1 = 101

uint8 NUM_CONTROLS = 12
float32[12] control      # [@range -1, 1] Normalized thrust. NaN maps to disarmed (stop the motors)
""",
    "px4_msgs/VehicleRatesSetpoint": """\
uint32 MESSAGE_VERSION = 0

uint64 timestamp  # time since system start (microseconds)

# body angular rates in FRD frame
float32 roll   # [rad/s] roll rate setpoint
float32 pitch  # [rad/s] pitch rate setpoint
float32 yaw    # [rad/s] yaw rate setpoint

float32[3] thrust_body  # Normalized thrust command in body NED frame [-1,1]

bool reset_integral  # Reset roll/pitch/yaw integrals (navigation logic change)
""",
    "px4_msgs/VehicleCommand": """\
# Vehicle Command uORB message. Follows the MAVLink COMMAND_INT / COMMAND_LONG definition.
# (Constants limited to the ones uavgnc uses.)

uint32 MESSAGE_VERSION = 0

uint64 timestamp  # [us] Time since system start.

uint16 VEHICLE_CMD_NAV_LAND = 21
uint16 VEHICLE_CMD_NAV_TAKEOFF = 22
uint16 VEHICLE_CMD_DO_SET_MODE = 176
uint16 VEHICLE_CMD_COMPONENT_ARM_DISARM = 400

int8 ARMING_ACTION_DISARM = 0
int8 ARMING_ACTION_ARM = 1

uint8 ORB_QUEUE_LENGTH = 8

float32 param1  # Parameter 1, as defined by MAVLink uint16 VEHICLE_CMD enum.
float32 param2
float32 param3
float32 param4
float64 param5
float64 param6
float32 param7
uint32 command  # Command ID.
uint8 target_system
uint8 target_component
uint8 source_system
uint16 source_component
uint8 confirmation
bool from_external

uint16 COMPONENT_MODE_EXECUTOR_START = 1000
""",
    "sensor_msgs/Imu": """\
# IMU data; a covariance with element 0 = -1 means "no estimate" (orientation of a plain IMU),
# all zeros means "unknown".
std_msgs/Header header

geometry_msgs/Quaternion orientation
float64[9] orientation_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance # Row major about x, y, z axes

geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance # Row major x, y z
""",
    "sensor_msgs/FluidPressure": """\
# Single pressure reading for fluids (air, water, etc) like atmospheric and barometric pressures.
std_msgs/Header header

float64 fluid_pressure  # Absolute pressure reading in Pascals.
float64 variance        # 0 is interpreted as variance unknown
""",
    "sensor_msgs/MagneticField": """\
# Measurement of the Magnetic Field vector at a specific location, in Tesla.
std_msgs/Header header

geometry_msgs/Vector3 magnetic_field # x, y, and z components of the field vector in Tesla
float64[9] magnetic_field_covariance # Row major about x, y, z axes; 0 = unknown
""",
    "sensor_msgs/Range": """\
# Single range reading from an active ranger (REP 117: -Inf too close, +Inf out of range).
std_msgs/Header header

uint8 ULTRASOUND=0
uint8 INFRARED=1

uint8 radiation_type    # the type of radiation used by the sensor [enum]

float32 field_of_view   # the size of the arc that the distance reading is valid for [rad]
float32 min_range       # minimum range value [m]
float32 max_range       # maximum range value [m]
float32 range           # range data [m]
float32 variance        # variance of the range sensor; 0 is interpreted as variance unknown
""",
    "sensor_msgs/BatteryState": """\
# Constants are chosen to match the enums in the linux kernel (include/linux/power_supply.h, 3.7).

# Power supply status constants
uint8 POWER_SUPPLY_STATUS_UNKNOWN = 0
uint8 POWER_SUPPLY_STATUS_CHARGING = 1
uint8 POWER_SUPPLY_STATUS_DISCHARGING = 2
uint8 POWER_SUPPLY_STATUS_NOT_CHARGING = 3
uint8 POWER_SUPPLY_STATUS_FULL = 4

# Power supply health constants
uint8 POWER_SUPPLY_HEALTH_UNKNOWN = 0
uint8 POWER_SUPPLY_HEALTH_GOOD = 1
uint8 POWER_SUPPLY_HEALTH_OVERHEAT = 2
uint8 POWER_SUPPLY_HEALTH_DEAD = 3
uint8 POWER_SUPPLY_HEALTH_OVERVOLTAGE = 4
uint8 POWER_SUPPLY_HEALTH_UNSPEC_FAILURE = 5
uint8 POWER_SUPPLY_HEALTH_COLD = 6
uint8 POWER_SUPPLY_HEALTH_WATCHDOG_TIMER_EXPIRE = 7
uint8 POWER_SUPPLY_HEALTH_SAFETY_TIMER_EXPIRE = 8

# Power supply technology (chemistry) constants
uint8 POWER_SUPPLY_TECHNOLOGY_UNKNOWN = 0
uint8 POWER_SUPPLY_TECHNOLOGY_NIMH = 1
uint8 POWER_SUPPLY_TECHNOLOGY_LION = 2
uint8 POWER_SUPPLY_TECHNOLOGY_LIPO = 3
uint8 POWER_SUPPLY_TECHNOLOGY_LIFE = 4
uint8 POWER_SUPPLY_TECHNOLOGY_NICD = 5
uint8 POWER_SUPPLY_TECHNOLOGY_LIMN = 6
uint8 POWER_SUPPLY_TECHNOLOGY_TERNARY = 7

std_msgs/Header  header
float32 voltage          # Voltage in Volts (Mandatory)
float32 temperature      # Temperature in Degrees Celsius (If unmeasured NaN)
float32 current          # Negative when discharging (A)  (If unmeasured NaN)
float32 charge           # Current charge in Ah  (If unmeasured NaN)
float32 capacity         # Capacity in Ah (last full capacity)  (If unmeasured NaN)
float32 design_capacity  # Capacity in Ah (design capacity)  (If unmeasured NaN)
float32 percentage       # Charge percentage on 0 to 1 range  (If unmeasured NaN)
uint8   power_supply_status     # The charging status as reported. Values defined above
uint8   power_supply_health     # The battery health metric. Values defined above
uint8   power_supply_technology # The battery chemistry. Values defined above
bool    present          # True if the battery is present

float32[] cell_voltage   # An array of individual cell voltages for each cell in the pack
                         # If individual voltages unknown but number of cells known set each to NaN
float32[] cell_temperature # An array of individual cell temperatures for each cell in the pack
                           # If individual temperatures unknown but number of cells known set each to NaN
string location          # The location into which the battery is inserted. (slot number or plug)
string serial_number     # The best approximation of the battery serial number
""",
    "px4_msgs/SensorOpticalFlow": """\
uint64 timestamp               # time since system start (microseconds)
uint64 timestamp_sample

uint32 device_id               # unique device ID of the sensor

float32[2] pixel_flow          # (radians) optical flow; positive for a RH rotation of the sensor about the body axis

float32[3] delta_angle         # (radians) accumulated gyro radians, positive for a RH rotation about the body axis
                               # (NaN if the flow sensor has no 3-axis gyro data)
bool delta_angle_available

float32 distance_m             # (meters) Distance to the center of the flow field
bool distance_available

uint32 integration_timespan_us # (microseconds) accumulation timespan in microseconds

uint8 quality                  # quality, 0: bad quality, 255: maximum quality

uint32 error_count

float32 max_flow_rate          # (radians/s) largest angular flow rate the sensor can measure reliably

float32 min_ground_distance    # (meters) minimum distance from ground for reliable operation
float32 max_ground_distance    # (meters) maximum distance from ground for reliable operation

uint8 MODE_UNKNOWN        = 0
uint8 MODE_BRIGHT         = 1
uint8 MODE_LOWLIGHT       = 2
uint8 MODE_SUPER_LOWLIGHT = 3

uint8 mode
""",
    "sensor_msgs/Image": """\
# An uncompressed image; (0, 0) is the top-left corner.
std_msgs/Header header # stamp: acquisition time; frame_id: the camera optical frame

uint32 height                # image height, that is, number of rows
uint32 width                 # image width, that is, number of columns

string encoding       # rgb8, mono8, 32FC1, ... (include/sensor_msgs/image_encodings.hpp)

uint8 is_bigendian    # is this data bigendian?
uint32 step           # Full row length in bytes
uint8[] data          # actual matrix data, size is (step * rows)
""",
    "sensor_msgs/CompressedImage": """\
# A compressed image.
std_msgs/Header header # stamp: acquisition time; frame_id: the camera optical frame
                       # (x right, y down, z into the image plane)

string format          # Specifies the format of the data
                       #   compressed_image_transport: "ORIG_PIXFMT; CODEC compressed [COMPRESSED_PIXFMT]"
                       #   with CODEC one of jpeg, png, tiff; plain "jpeg" or "png" is read as bgr8/mono8
uint8[] data           # Compressed image buffer
""",
    "sensor_msgs/RegionOfInterest": """\
uint32 x_offset  # Leftmost pixel of the ROI
uint32 y_offset  # Topmost pixel of the ROI
uint32 height    # Height of ROI
uint32 width     # Width of ROI
bool do_rectify
""",
    "sensor_msgs/CameraInfo": """\
# Meta information of a camera: calibration (pinhole K, distortion D, rectification R, projection P).
std_msgs/Header header

uint32 height
uint32 width

string distortion_model  # plumb_bob: (k1, k2, t1, t2, k3)
float64[] d
float64[9]  k # 3x3 row-major intrinsic matrix
float64[9]  r # 3x3 row-major rectification matrix
float64[12] p # 3x4 row-major projection matrix

uint32 binning_x
uint32 binning_y

RegionOfInterest roi
""",
    "sensor_msgs/PointField": """\
# The name, offset, datatype and count of one field of a PointCloud2 point.
uint8 INT8    = 1
uint8 UINT8   = 2
uint8 INT16   = 3
uint8 UINT16  = 4
uint8 INT32   = 5
uint8 UINT32  = 6
uint8 FLOAT32 = 7
uint8 FLOAT64 = 8

string name      # Name of field
uint32 offset    # Offset from start of point struct
uint8  datatype  # Datatype enumeration, see above
uint32 count     # How many elements in the field
""",
    "sensor_msgs/PointCloud2": """\
# A collection of N-dimensional points, which may contain additional information such as normals,
# intensity, etc. The point data is stored as a binary blob, its layout described by "fields".
std_msgs/Header header

uint32 height  # 2D structure of the point cloud; unordered clouds have height 1
uint32 width   # and width the length of the cloud

PointField[] fields  # Describes the channels and their layout in the binary data blob.

bool    is_bigendian # Is this data bigendian?
uint32  point_step   # Length of a point in bytes
uint32  row_step     # Length of a row in bytes
uint8[] data         # Actual point data, size is (row_step*height)

bool is_dense        # True if there are no invalid points
""",
    "uavgnc_msgs/VehicleStatus": """\
# Commander state of the uavgnc flight controller.
std_msgs/Header header
string mode  # one of the constants below
string MODE_DISARMED = "disarmed"
string MODE_ARMED = "armed"
string MODE_TAKEOFF = "takeoff"
string MODE_HOLD = "hold"
string MODE_OFFBOARD = "offboard"
string MODE_LAND = "land"
bool armed
bool landed
bool failsafe
string reason  # why the last transition or failsafe happened
""",
    "uavgnc_msgs/ContactEvent": """\
# A collision seen by the simulator (ground truth).
std_msgs/Header header
string other  # name of the touched geom
bool crash    # true for obstacles and nets
float64 speed  # [m/s] speed at contact
""",
    "uavgnc_msgs/TargetSighting": """\
# A marker seen by a team camera, in map (header.frame_id); header.stamp is the capture time.
std_msgs/Header header
int32 id
string source                 # the camera (ptz, ...)
geometry_msgs/Point position  # [m] marker centre in map
float64[9] covariance         # [m^2] row-major 3 x 3
""",
    "uavgnc_msgs/PtzCommand": """\
# Where the ground station points the PTZ camera.
std_msgs/Header header
float64 pan   # [rad] ENU azimuth of the optical axis
float64 tilt  # [rad] below the horizontal
float64 zoom  # zoom factor
""",
    "uavgnc_msgs/MissionState": """\
# A transition of the mission state machine.
std_msgs/Header header
string state
string previous
string reason
""",
    "uavgnc_msgs/MarkerDetection": """\
# A fiducial marker (ArUco or AprilTag) seen in one image; frame_id is the camera optical frame.
std_msgs/Header header
string dictionary
int32 id
# corners in pixels, OpenCV order (tl, tr, br, bl): x0 y0 x1 y1 x2 y2 x3 y3
float64[8] corners
float64 marker_size         # [m] side of the marker (NaN: unknown)
float64 pixel_sigma         # [px] corner noise the covariance assumes (NaN: unknown)
float64 reprojection_error  # [px] RMS corner residual of the pose (NaN: no pose)
# Marker pose in the camera frame (valid only if has_pose); covariance over (x, y, z, rot x, rot y, rot z).
# Without a pose has_pose is false and every pose field (position, orientation, covariance) is NaN.
bool has_pose
geometry_msgs/PoseWithCovariance pose
""",
    "uavgnc_msgs/QrDetection": """\
# A decoded QR code seen in one image; frame_id is the camera optical frame.
std_msgs/Header header
string text
# corners in pixels, the code's own order (tl, tr, br, bl): x0 y0 x1 y1 x2 y2 x3 y3
float64[8] corners
float64 size                # [m] side of the symbol without its quiet zone (NaN: unknown)
float64 pixel_sigma         # [px] corner noise the covariance assumes (NaN: unknown)
float64 reprojection_error  # [px] RMS corner residual of the pose (NaN: no pose)
# Code pose in the camera frame (valid only if has_pose); covariance over (x, y, z, rot x, rot y, rot z).
# Without a pose has_pose is false and every pose field (position, orientation, covariance) is NaN.
bool has_pose
geometry_msgs/PoseWithCovariance pose
""",
    "uavgnc_msgs/PoleDetection": """\
# A coloured pole seen by one camera; angles in the forward-left-up axes of the levelled camera.
std_msgs/Header header
string color
float64 azimuth    # [rad] positive to the left
float64 elevation  # [rad] positive up
float64 distance   # [m] horizontal range to the pole axis
geometry_msgs/Point point  # [m] pole axis point at the blob centroid row, in the optical frame
int32[4] bbox      # [px] x, y, width, height of the blob
int32 area         # [px] blob area
bool full_height   # the whole pole is in the image and its height gave the distance
""",
    "uavgnc_msgs/TextReading": """\
# A string read from one image (the LDC 2021 reward label); frame_id is the camera optical frame.
std_msgs/Header header
string text
float64[] confidence        # per character, in [0, 1]
float64 min_digit_height    # [px] smallest character height in the image (NaN: unknown)
int32 marker_id             # the robot marker the label was found next to (-1: unknown)
float64[8] corners          # [px] label quadrilateral tl tr br bl: x0 y0 x1 y1 x2 y2 x3 y3 (NaN: unknown)
""",
    "uavgnc_msgs/TapeSquareDetection": """\
# The nearest white-tape floor square; frame_id is the camera optical frame.
std_msgs/Header header
float64[2] center_px  # [px] square centre in the image
float64[8] corners    # [px] inner tape corners: x0 y0 x1 y1 x2 y2 x3 y3
geometry_msgs/Point center  # [m] centre on the floor in the optical frame (NaN: unknown)
float64 side          # [m] mean side length on the floor (NaN: unknown)
int32 count           # squares found in the image
""",
}

_PRIMITIVES = frozenset(
    {"bool", "byte", "char", "float32", "float64", "string", "wstring"}
    | {f"{sign}int{bits}" for sign in ("", "u") for bits in (8, 16, 32, 64)}
)
_FIELD = re.compile(r"^\s*([A-Za-z_][\w/]*)")


def _short(datatype: str) -> str:
    """``pkg/msg/Type`` or ``pkg/Type`` → ``pkg/Type``."""
    parts = datatype.split("/")
    if len(parts) == 3 and parts[1] == "msg":
        return f"{parts[0]}/{parts[2]}"
    if len(parts) == 2:
        return datatype
    raise KeyError(f"not a ROS 2 message type name: {datatype!r}")


def _dependencies(name: str) -> list[str]:
    """Direct complex field types of ``name`` (``pkg/Type``), in order of appearance."""
    pkg = name.split("/")[0]
    deps: list[str] = []
    for line in _OWN[name].splitlines():
        text = line.split("#", 1)[0]
        match = _FIELD.match(text)
        if match is None or "=" in text:
            continue  # blank, comment or constant
        ftype = re.sub(r"\[.*$", "", match.group(1))
        base = ftype.split("<=")[0]
        if base in _PRIMITIVES:
            continue
        dep = base if "/" in base else f"{pkg}/{base}"
        if dep not in deps:
            deps.append(dep)
    return deps


def _concatenate(name: str) -> str:
    order: list[str] = []

    def visit(n: str) -> None:
        for dep in _dependencies(n):
            if dep not in order and dep != name:
                order.append(dep)
                visit(dep)

    visit(name)
    parts = [_OWN[name].rstrip("\n")]
    for dep in order:
        parts += [SEPARATOR, f"MSG: {dep}", _OWN[dep].rstrip("\n")]
    return "\n".join(parts) + "\n"


def _full(short: str) -> str:
    pkg, typ = short.split("/")
    return f"{pkg}/msg/{typ}"


#: Full schema text of every type uavgnc logs, keyed by ``pkg/msg/Type`` (read-only).
MSGDEFS = MappingProxyType({_full(name): _concatenate(name) for name in _OWN})


def msgdef(datatype: str) -> str:
    """The concatenated schema of ``datatype`` (``pkg/msg/Type`` or ``pkg/Type``); KeyError names it."""
    try:
        return MSGDEFS[_full(_short(datatype))]
    except KeyError:
        raise KeyError(f"no ROS 2 message definition for {datatype!r}") from None
