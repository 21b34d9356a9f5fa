"""GIVEN bus messages of every type WHEN logged with McapLogger THEN mcap_ros2 decodes the same numbers."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from mcap.reader import make_reader

from uavgnc.core.bus import TopicBus
from uavgnc.core.detections import (
    MarkerDetection,
    PoleDetection,
    PoseWithCovariance,
    QrDetection,
    TapeSquareDetection,
    TextReading,
)
from uavgnc.core.messages import (
    AttitudeSetpoint,
    BatteryState,
    CameraInfo,
    CommandKind,
    CompressedImage,
    ContactEvent,
    FlightMode,
    FluidPressure,
    Image,
    Imu,
    MagneticField,
    MotorCommands,
    Odometry,
    OpticalFlow,
    PointCloud,
    Range,
    RateSetpoint,
    TFMessage,
    TrajectorySetpoint,
    TransformStamped,
    VehicleCommand,
    VehicleStatus,
)
from uavgnc.core.mission_messages import MissionState, PtzCommand, TargetSighting
from uavgnc.io.mcap_log import McapLogger, read_mcap
from uavgnc.io.ros2_convert import CONVERTERS

T_US = 12_345_678  # 12.345678 s
Q = np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2])  # (w, x, y, z)


def _tf(t_us: int = T_US) -> TransformStamped:
    return TransformStamped(t_us, "odom", "base_link", [1.0, 2.0, 3.0], Q)


SAMPLES = {
    "/odom": Odometry(T_US, [1.0, -2.0, 3.5], Q, [0.1, 0.2, 0.3], [-0.4, 0.5, -0.6], "odom", "base_link"),
    "/setpoint/trajectory": TrajectorySetpoint(T_US, position=[1.0, math.nan, 2.0], velocity=[0.5, 0.0, 0.25], yaw=0.7),
    "/setpoint/attitude": AttitudeSetpoint(T_US, Q, [0.1, -0.2, 0.3], thrust_n=9.81, thrust_normalized=0.45),
    "/setpoint/rates": RateSetpoint(T_US, [0.1, 0.2, 0.3], [0.01, 0.02, 0.03], thrust_n=9.81),
    "/fcu/motors": MotorCommands(T_US, [0.1, 0.2, 0.3, 0.4]),
    "/tf_edge": _tf(),
    "/tf": TFMessage(T_US, (_tf(), TransformStamped(T_US + 1, "map", "odom", [-1.0, 0.0, 0.5]))),
    "/fcu/command": VehicleCommand(T_US, CommandKind.TAKEOFF, 1.5),
    "/fcu/status": VehicleStatus(
        T_US, FlightMode.OFFBOARD, armed=True, landed=False, failsafe=True, reason="vision lost"
    ),
    "/sim/contact": ContactEvent(T_US, "pole_3", crash=True, speed_m_s=1.25),
    "/sensors/imu": Imu(T_US, [0.01, -0.02, 0.03], [0.1, 0.2, 9.81]),
    "/sensors/baro": FluidPressure(T_US, 101_000.5, 1.44),
    "/sensors/mag": MagneticField(T_US, [1.3e-6, 22.7e-6, -41.2e-6]),
    "/sensors/lidar_down": Range(T_US, 1.234, 0.05, 40.0, 0.008, "lidar_down"),
    "/sensors/optical_flow": OpticalFlow(T_US, [0.01, -0.02], [0.001, 0.002, 0.003], 20_000, 200),
    "/camera/image": Image(T_US, np.zeros((2, 3), dtype=np.uint8), "mono8", "camera_optical"),
    "/camera/info": CameraInfo(T_US, 3, 2, np.eye(3), np.zeros(5), "camera_optical"),
    "/camera/points": PointCloud(T_US, np.zeros((4, 3), dtype=np.float32), "camera_optical"),
    "/camera/image/compressed": CompressedImage(T_US, "png", b"\x89PNG\r\n\x1a\n", "camera_optical"),
    "/detections/marker": MarkerDetection(
        T_US, 7, [[0, 0], [10, 0], [10, 10], [0, 10]], "DICT_4X4_50",
        pose=PoseWithCovariance([0.1, 0.2, 1.5], Q, np.eye(6)), marker_size_m=0.2,
    ),
    "/detections/qr": QrDetection(T_US, "gate 3", [[0, 0], [10, 0], [10, 10], [0, 10]]),
    "/detections/pole": PoleDetection(T_US, "red", 0.1, -0.05, 4.2, [0.4, 0.2, 4.2], (10, 20, 5, 40), 180),
    "/detections/tape": TapeSquareDetection(T_US, [320.0, 240.0], [[300, 220], [340, 220], [340, 260], [300, 260]]),
    "/down/reward": TextReading(T_US, "5273918406", np.full(10, 0.9), 14.5, 23, "down_optical_frame"),
    "/ground_station/sightings": TargetSighting(T_US, 23, [1.0, -2.0, 0.09], 0.01 * np.eye(3)),
    "/ground_station/ptz_command": PtzCommand(T_US, 2.5, 0.3, 4.0),
    "/mission/state": MissionState(T_US, "tracking", "probabilistic_exploration", "intruder 23 seen"),
    "/fmu/out/battery_status": BatteryState(T_US, 15.2, 42.5, 12.0, 16.0, 0.75, power_w=646.0, n_cells=4),
}


@pytest.fixture
def logged(tmp_path):
    """The samples published twice on a bus recorded by McapLogger, then read back."""
    path = tmp_path / "log.mcap"
    bus = TopicBus()
    with McapLogger(path) as logger:
        bus.add_recorder(logger.record)
        for repeat in range(2):
            for topic, msg in SAMPLES.items():
                bus.publish(topic, msg if repeat == 0 else _later(msg))
    by_topic: dict[str, list] = {}
    for topic, datatype, log_time, decoded in read_mcap(path):
        by_topic.setdefault(topic, []).append((datatype, log_time, decoded))
    return path, logger, by_topic


def _later(msg):
    """Same message 1 s later (a new frozen instance)."""
    return replace(msg, t_us=msg.t_us + 1_000_000)


def _first(logged, topic):
    return logged[2][topic][0]


def _quat_ok(q, expected_wxyz):
    assert (q.x, q.y, q.z, q.w) == pytest.approx(tuple(expected_wxyz[[1, 2, 3, 0]]))


def _stamp_ok(header, frame_id=None):
    assert header.stamp.sec == 12
    assert header.stamp.nanosec == 345_678_000
    if frame_id is not None:
        assert header.frame_id == frame_id


def test_every_message_class_is_covered():
    assert {type(m) for m in SAMPLES.values()} == set(CONVERTERS)


def test_all_topics_written_twice_with_log_time_in_ns(logged):
    _, logger, by_topic = logged
    assert set(by_topic) == set(SAMPLES)
    for topic, rows in by_topic.items():
        assert [log_time for _, log_time, _ in rows] == [T_US * 1000, T_US * 1000 + 1_000_000_000]
        assert rows[0][0] == CONVERTERS[type(SAMPLES[topic])][0]
        assert logger.counts[topic] == 2


def test_schemas_registered_once_per_datatype(logged):
    path, logger, _ = logged
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    names = [s.name for s in summary.schemas.values()]
    assert len(names) == len(set(names)) == len(SAMPLES) == logger.schema_count
    assert len(summary.channels) == len(SAMPLES)
    assert summary.statistics.message_count == 2 * len(SAMPLES)


def test_odometry(logged):
    datatype, _, m = _first(logged, "/odom")
    assert datatype == "nav_msgs/msg/Odometry"
    _stamp_ok(m.header, frame_id="odom")
    assert m.child_frame_id == "base_link"
    p = m.pose.pose.position
    assert (p.x, p.y, p.z) == (1.0, -2.0, 3.5)
    _quat_ok(m.pose.pose.orientation, Q)
    v, w = m.twist.twist.linear, m.twist.twist.angular
    assert (v.x, v.y, v.z) == (0.1, 0.2, 0.3)
    assert (w.x, w.y, w.z) == (-0.4, 0.5, -0.6)
    assert list(m.pose.covariance) == [0.0] * 36


def test_trajectory_setpoint_nan_sets_ignore_bits(logged):
    datatype, _, m = _first(logged, "/setpoint/trajectory")
    assert datatype == "mavros_msgs/msg/PositionTarget"
    assert m.coordinate_frame == 1  # FRAME_LOCAL_NED: mavros' ENU local frame on the ROS side
    # IGNORE_PY | IGNORE_AFX | IGNORE_AFY | IGNORE_AFZ | IGNORE_YAW_RATE
    assert m.type_mask == 2 | 64 | 128 | 256 | 2048
    assert (m.position.x, m.position.y, m.position.z) == (1.0, 0.0, 2.0)
    assert (m.velocity.x, m.velocity.y, m.velocity.z) == (0.5, 0.0, 0.25)
    a = m.acceleration_or_force
    assert (a.x, a.y, a.z) == (0.0, 0.0, 0.0)
    assert m.yaw == pytest.approx(0.7, abs=1e-7)  # float32
    assert m.yaw_rate == 0.0


def test_attitude_setpoint(logged):
    datatype, _, m = _first(logged, "/setpoint/attitude")
    assert datatype == "mavros_msgs/msg/AttitudeTarget"
    _stamp_ok(m.header)
    assert m.type_mask == 0
    _quat_ok(m.orientation, Q)
    assert (m.body_rate.x, m.body_rate.y, m.body_rate.z) == (0.1, -0.2, 0.3)
    assert m.thrust == pytest.approx(0.45, abs=1e-7)


def test_rate_setpoint_in_frd(logged):
    datatype, _, m = _first(logged, "/setpoint/rates")
    assert datatype == "px4_msgs/msg/VehicleRatesSetpoint"
    assert m.timestamp == T_US
    assert (m.roll, m.pitch, m.yaw) == pytest.approx((0.1, -0.2, -0.3), abs=1e-7)
    assert all(math.isnan(t) for t in m.thrust_body)
    assert m.reset_integral is False


def test_motor_commands_padded_with_nan(logged):
    datatype, _, m = _first(logged, "/fcu/motors")
    assert datatype == "px4_msgs/msg/ActuatorMotors"
    assert m.timestamp == m.timestamp_sample == T_US
    assert len(m.control) == 12
    assert list(m.control[:4]) == pytest.approx([0.1, 0.2, 0.3, 0.4], abs=1e-7)
    assert all(math.isnan(c) for c in m.control[4:])


def test_transform_stamped_and_tf_message(logged):
    datatype, _, m = _first(logged, "/tf_edge")
    assert datatype == "geometry_msgs/msg/TransformStamped"
    _stamp_ok(m.header, frame_id="odom")
    assert m.child_frame_id == "base_link"
    t = m.transform.translation
    assert (t.x, t.y, t.z) == (1.0, 2.0, 3.0)
    _quat_ok(m.transform.rotation, Q)

    datatype, _, tf = _first(logged, "/tf")
    assert datatype == "tf2_msgs/msg/TFMessage"
    assert [e.child_frame_id for e in tf.transforms] == ["base_link", "odom"]
    second = tf.transforms[1]
    assert second.header.frame_id == "map"
    assert second.header.stamp.nanosec == 345_679_000
    r = second.transform.rotation
    assert (r.x, r.y, r.z, r.w) == (0.0, 0.0, 0.0, 1.0)  # identity default (w, x, y, z) = (1, 0, 0, 0)


def test_vehicle_command(logged):
    datatype, _, m = _first(logged, "/fcu/command")
    assert datatype == "px4_msgs/msg/VehicleCommand"
    assert m.timestamp == T_US
    assert m.command == 22  # VEHICLE_CMD_NAV_TAKEOFF
    assert m.param7 == pytest.approx(1.5)
    assert math.isnan(m.param5) and math.isnan(m.param6)
    assert (m.target_system, m.target_component, m.from_external) == (1, 1, True)


def test_vehicle_status_and_contact(logged):
    datatype, _, s = _first(logged, "/fcu/status")
    assert datatype == "uavgnc_msgs/msg/VehicleStatus"
    _stamp_ok(s.header)
    assert (s.mode, s.armed, s.landed, s.failsafe, s.reason) == ("offboard", True, False, True, "vision lost")

    datatype, _, c = _first(logged, "/sim/contact")
    assert datatype == "uavgnc_msgs/msg/ContactEvent"
    _stamp_ok(c.header, frame_id="map")
    assert (c.other, c.crash, c.speed) == ("pole_3", True, 1.25)


def test_unknown_type_raises_type_error_naming_it(tmp_path):
    class Bogus:
        t_us = 0

    with McapLogger(tmp_path / "x.mcap") as logger, pytest.raises(TypeError, match="Bogus"):
        logger.record("/bogus", Bogus())


def test_record_after_close_and_negative_time_fail(tmp_path):
    logger = McapLogger(tmp_path / "x.mcap")
    with pytest.raises(ValueError, match="negative"):
        logger.record("/m", MotorCommands(-1, [0.0]))
    logger.close()
    logger.close()  # idempotent
    with pytest.raises(RuntimeError, match="closed"):
        logger.record("/m", MotorCommands(0, [0.0]))
    assert read_mcap(tmp_path / "x.mcap") == []
