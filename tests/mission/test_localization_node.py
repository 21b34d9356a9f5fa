"""The companion's localization node (§4.3.2 in the loop): pose history, map ↔ odom frames, fusion order."""

import math

import numpy as np
import pytest

from uavgnc.core.detections import MarkerDetection, PoseWithCovariance
from uavgnc.core.known_map import KnownMap, MapBox
from uavgnc.core.messages import Odometry, Range, TrajectorySetpoint, TransformStamped
from uavgnc.core.rotations import quat_angle_between, quat_exp
from uavgnc.core.transforms import Transform
from uavgnc.mission.companion import CompanionInputs, CompanionOutputs
from uavgnc.mission.localization import MapFrameFlight, MarkerMapSource, OdometryHistory
from uavgnc.nav.marker_localization import MarkerLocalizer, MarkerLocalizerParams

Q_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # optical frame looking down from a level body: x→x, z→−z (180° about x)


def _odom(t_us, p, q=(1.0, 0.0, 0.0, 0.0)):
    return Odometry(t_us, np.asarray(p, float), np.asarray(q, float), np.zeros(3), np.zeros(3), frame_id="odom")


def test_history_interpolates_position_and_orientation_and_refuses_what_it_does_not_cover():
    h = OdometryHistory(horizon_us=1_000_000, tolerance_us=10_000)
    qa, qb = quat_exp([0, 0, 0.0]), quat_exp([0, 0, 0.2])
    h.add(_odom(0, [0, 0, 0], qa))
    h.add(_odom(20_000, [0.2, 0, 1], qb))
    mid = h.at(5_000)
    np.testing.assert_allclose(mid.position, [0.05, 0, 0.25])
    assert quat_angle_between(mid.orientation, quat_exp([0, 0, 0.05])) < 1e-3
    assert h.at(25_000) is not None and h.at(40_000) is None  # beyond the tolerance
    h.add(_odom(20_000, [9, 9, 9]))  # a repeated stamp is ignored
    np.testing.assert_allclose(h.at(20_000).position, [0.2, 0, 1])
    for k in range(2, 80):
        h.add(_odom(k * 20_000, [0, 0, 0]))
    assert h.at(0) is None  # dropped: older than the horizon


class _Recorder:
    """A map-frame program that records what it sees and asks for a fixed map-frame set-point."""

    subscriptions = ("/inner/topic",)

    def __init__(self):
        self.seen: list[CompanionInputs] = []
        self.finished = False

    def step(self, inputs):
        self.seen.append(inputs)
        return CompanionOutputs(setpoint=TrajectorySetpoint(inputs.t_us, np.array([5.0, 2.0, 1.5]), np.zeros(3),
                                                            np.zeros(3), 0.0, 0.0))


def _node(bias=(3.0, -1.0, 0.0)):
    loc = MarkerLocalizer(MarkerLocalizerParams(initial_sigma_m=1.0), {7: [4.0, 0.0, 0.0]},
                          {"down_optical_frame": Transform(np.zeros(3), Q_DOWN)}, initial_bias=bias)
    inner = _Recorder()
    return MapFrameFlight(inner, MarkerMapSource(loc, ["/down/markers"], "/alt")), inner, loc


def test_inner_program_flies_in_map_and_the_flight_controller_gets_odom():
    node, inner, _loc = _node()
    out = node.step(CompanionInputs(100_000, _odom(100_000, [1.0, 1.0, 1.0]), None, (("/inner/topic", "x"),)))
    np.testing.assert_allclose(inner.seen[0].odometry.position, [4.0, 0.0, 1.0])  # b + p_OB
    assert inner.seen[0].odometry.frame_id == "map" and inner.seen[0].messages == (("/inner/topic", "x"),)
    np.testing.assert_allclose(out.setpoint.position, [2.0, 3.0, 1.5])  # map set-point − b
    (tf,) = out.transforms
    assert (tf.frame_id, tf.child_frame_id) == ("map", "odom")
    np.testing.assert_allclose(tf.translation, [3.0, -1.0, 0.0])
    assert set(node.subscriptions) == {"/inner/topic", "/down/markers", "/alt"}


def _detection(t_us, t_CT, marker_id=7):
    return MarkerDetection(t_us=t_us, marker_id=marker_id, corners=np.zeros((4, 2)), dictionary="DICT_4X4_50",
                           frame_id="down_optical_frame",
                           pose=PoseWithCovariance(np.asarray(t_CT, float), np.array([1.0, 0, 0, 0]),
                                                   np.eye(6) * 1e-4),
                           marker_size_m=0.5)


def test_a_late_marker_is_fused_against_the_pose_of_its_capture_time_after_the_fusion_delay():
    true_bias = np.array([3.2, -0.9, 0.0])
    node, _inner, loc = _node()
    marker_map = np.array([4.0, 0.0, 0.0])
    # the drone moves along x in odom at 1 m/s; the frame is taken at 0.50 s and delivered at 0.56 s
    poses = {t: _odom(t, [t * 1e-6, 0.0, 1.5]) for t in range(0, 1_000_001, 20_000)}
    p_at_capture = np.array([0.5, 0.0, 1.5])
    t_BC = marker_map - (true_bias + p_at_capture)  # level body, camera at the body origin
    t_CT = np.array([t_BC[0], -t_BC[1], -t_BC[2]])  # R_CB = R_BC^T for Q_DOWN
    for t, odom in poses.items():
        msgs = (("/down/markers", _detection(500_000, t_CT)),) if t == 560_000 else ()
        node.step(CompanionInputs(t, odom, None, msgs))
        if t == 580_000:
            assert loc.counts.marker_accepted == 0  # still waiting in the fusion buffer
    assert loc.counts.marker_accepted == 1
    np.testing.assert_allclose(loc.bias, true_bias, atol=0.01)


def test_foreign_markers_and_readings_without_a_pose_are_counted_not_fused():
    node, _inner, loc = _node()
    node.step(CompanionInputs(0, None, None, (("/down/markers", _detection(0, [0, 0, 1], marker_id=21)),
                                             ("/alt", Range(0, 1.0, 0.05, 40.0, 0.05, "lidar_down")))))
    for t in range(100_000, 400_001, 20_000):
        node.step(CompanionInputs(t, _odom(t, [0, 0, 1]), None))
    assert node.not_for_filter == 1 and node.unmatched == 1  # the range reading predates every estimate
    assert loc.counts.marker_accepted == loc.counts.range_accepted == loc.counts.invalid == 0
    assert np.all(np.isfinite(loc.bias))


def test_known_map_gives_both_box_spellings_and_ground_height():
    km = KnownMap((-10, -5, 0), (10, 5, 3), (MapBox((1.0, -1.0), (1.0, 2.0), 2.0),), {10: (1.0, -1.0, 2.0)})
    assert km.corner_boxes() == ((0.5, -2.0, 0.0, 1.5, 0.0, 2.0),)
    assert km.footprint_boxes() == ((1.0, -1.0, 1.0, 2.0, 2.0),)
    assert km.ground_height(1.2, -0.1) == 2.0 and km.ground_height(3, 3) == 0.0
    assert math.isclose(km.marker_array()[10][2], 2.0)


@pytest.mark.parametrize("mount_z", [-0.06, 0.0])
def test_altimeter_mount_offset_is_part_of_the_height_model(mount_z):
    loc = MarkerLocalizer(MarkerLocalizerParams(), {}, {}, initial_bias=(0, 0, 0), altimeter_mount_m=(0, 0, mount_z))
    # body at 1.5 m in map, odom z = 1.5 (b_z = 0): the sensor 6 cm below reads 1.44 m
    for k in range(50):
        reading = Range(k * 10_000, 1.5 + mount_z, 0.05, 40.0, 0.05, "lidar_down")
        loc.update_range(reading, _odom(k * 10_000, [0, 0, 1.5]))
    assert abs(loc.bias[2]) < 0.005


class _TurnedSource:
    """A drift source with a fixed map → odom edge: ψ_MO = 30°, b_MO = (1, 2, 0.5)."""

    topics = ()
    psi = math.radians(30.0)
    bias = np.array([1.0, 2.0, 0.5])
    yaw_variance = 1e-4

    def accepts(self, message):
        return True

    def fuse(self, topic, message, odom):
        raise AssertionError("no readings here")

    def position_covariance(self, odom):
        return np.eye(3) * 1e-4

    def transform(self, t_us):
        return TransformStamped(t_us, "map", "odom", self.bias,
                                np.array([math.cos(self.psi / 2), 0.0, 0.0, math.sin(self.psi / 2)]))


class _Asks:
    """A map-frame program asking for one given set-point."""

    finished = False

    def __init__(self, sp):
        self.sp, self.seen = sp, []

    def step(self, inputs):
        self.seen.append(inputs.odometry)
        return CompanionOutputs(setpoint=self.sp)


def test_a_turned_map_to_odom_edge_rotates_odometry_and_set_points_and_keeps_free_axes_free():
    src = _TurnedSource()
    c, s = math.cos(src.psi), math.sin(src.psi)
    R_MO = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    sp = TrajectorySetpoint(0, np.array([4.0, -1.0, 1.5]), np.array([0.3, 0.1, 0.0]), np.array([0.0, 0.2, 0.0]),
                            3.0, 0.1)
    inner = _Asks(sp)
    out = MapFrameFlight(inner, src).step(CompanionInputs(0, _odom(0, [2.0, 1.0, 1.0]), None))
    seen = inner.seen[0]
    np.testing.assert_allclose(seen.position, R_MO @ [2.0, 1.0, 1.0] + src.bias)  # p_MB = R_MO p_OB + b_MO
    assert math.degrees(quat_angle_between(seen.orientation, src.transform(0).rotation)) < 1e-9
    assert seen.pose_covariance[5, 5] == pytest.approx(1e-4)
    o = out.setpoint
    np.testing.assert_allclose(o.position, R_MO.T @ (sp.position - src.bias))  # p_O = R_MOᵀ (p_M − b_MO)
    np.testing.assert_allclose(o.velocity, R_MO.T @ sp.velocity)
    np.testing.assert_allclose(o.acceleration, R_MO.T @ sp.acceleration)
    assert o.yaw == pytest.approx(3.0 - src.psi) and o.yaw_rate == 0.1
    # a reactive-style set-point: altitude held, horizontal velocity commanded (NaN = not controlled)
    free = TrajectorySetpoint(0, np.array([math.nan, math.nan, 1.5]), np.array([0.4, 0.0, math.nan]),
                              np.full(3, math.nan), math.nan, math.nan)
    out = MapFrameFlight(_Asks(free), src).step(CompanionInputs(0, _odom(0, [0.0, 0.0, 1.0]), None))
    o = out.setpoint
    assert np.all(np.isnan(o.position[:2])) and o.position[2] == pytest.approx(1.0)
    np.testing.assert_allclose(o.velocity[:2], R_MO[:2, :2].T @ [0.4, 0.0])
    assert math.isnan(o.velocity[2]) and math.isnan(o.yaw) and np.all(np.isnan(o.acceleration))
