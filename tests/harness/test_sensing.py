"""Sensors in the closed loop: every sensor of a vehicle is published at its rate, deterministically."""

import numpy as np
import pytest

from uavgnc.core.messages import CompressedImage, Imu, Odometry
from uavgnc.harness.loop import ClosedLoop, LoopParams
from uavgnc.harness.sensing import SensingParams
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.flights import ScriptedFlight, Shape
from uavgnc.sim.vehicles import vehicle_spec


def _run(seed, cameras=True, duration=4.0):
    got: dict[str, list] = {}
    loop = ClosedLoop(load_arena("ldc"), vehicle_spec("rog2"), ScriptedFlight(Shape.HOVER),
                      LoopParams(duration_s=duration), sensing=SensingParams(cameras=cameras), seed=seed,
                      recorders=(lambda topic, msg: got.setdefault(topic, []).append(msg),))
    loop.run()
    return got


def test_rates_latency_and_content_of_the_sensor_topics():
    got = _run(seed=4)
    imu = got["/sensors/imu"]
    assert all(isinstance(m, Imu) for m in imu)
    assert abs(len(imu) - 200 * 4.0) <= 2  # 200 Hz ADIS16448
    assert abs(len(got["/zed/odom"]) - 30 * 4.0) <= 3 and isinstance(got["/zed/odom"][0], Odometry)
    frames = got["/zed/image/compressed"]
    assert isinstance(frames[0], CompressedImage) and frames[0].data[:2] == b"\xff\xd8"  # JPEG
    assert len(got["/down/image/compressed"]) >= 30 * 4.0 - 3
    # at rest on the pad before take-off the IMU reads +g along body z
    np.testing.assert_allclose(imu[0].linear_acceleration, [0.0, 0.0, 9.81], atol=0.1)


def test_same_seed_same_sensor_readings_other_seed_other_noise():
    a, b, c = (_run(seed=s, cameras=False, duration=2.0) for s in (9, 9, 10))
    acc = [np.array([m.linear_acceleration for m in run["/sensors/imu"]]) for run in (a, b, c)]
    np.testing.assert_array_equal(acc[0], acc[1])
    assert not np.array_equal(acc[0], acc[2])


def test_fast_mode_marker_detections_at_the_camera_rate_with_its_latency():
    got: dict[str, list] = {}
    sensing = SensingParams(cameras=False, point_cloud_rate_hz=0.0, detectors=("markers",))
    loop = ClosedLoop(load_arena("ldc"), vehicle_spec("rog2"), ScriptedFlight(Shape.HOVER), LoopParams(duration_s=2.0),
                      sensing=sensing, seed=1, recorders=(lambda topic, msg: got.setdefault(topic, []).append(msg),))
    delivered: list[tuple[int, int]] = []
    loop.bus.subscribe("/down/markers", lambda m: delivered.append((loop.scheduler.now_us, m.t_us)))
    loop.run()
    down = got["/down/markers"]
    assert {m.marker_id for m in down} == {1}  # the take-off pad under the vehicle (OpenMV, 30 Hz)
    late = [m for m in down if m.t_us >= 1_000_000]  # on the pad the marker is too close to be seen whole
    assert len(late) >= 0.9 * 30 * 1.0
    assert all(m.frame_id == "down_optical_frame" and m.pose is not None for m in down)
    assert all(now - t == 30_000 for now, t in delivered)  # OpenMV latency 30 ms
    assert "/zed/image/compressed" not in got  # nothing rendered


def test_unknown_detector_kind_is_refused_by_name():
    with pytest.raises(ValueError, match="unknown detector 'tape'"):
        SensingParams(detectors=("markers", "tape"))


def _marker_run(perception: str) -> tuple[list, list[tuple[int, int]], set[str]]:
    got: dict[str, list] = {}
    sensing = SensingParams(cameras=False, point_cloud_rate_hz=0.0, detectors=("markers",), perception=perception,
                            rendered_cameras=("down",))
    loop = ClosedLoop(load_arena("ldc"), vehicle_spec("rog2"), ScriptedFlight(Shape.HOVER), LoopParams(duration_s=2.0),
                      sensing=sensing, seed=1, recorders=(lambda topic, msg: got.setdefault(topic, []).append(msg),))
    delivered: list[tuple[int, int]] = []
    loop.bus.subscribe("/down/markers", lambda m: delivered.append((loop.scheduler.now_us, m.t_us)))
    loop.run()
    loop.sensors.close()
    return got["/down/markers"], delivered, set(got)


def test_rendered_mode_runs_the_aruco_detector_on_the_down_camera_frames_like_the_fast_mode():
    """The same hover over pad 1 with the down camera's markers from rendered OpenMV frames (OpenCV ArUco +
    IPPE PnP) and from the geometric fast mode: the same message type, topic, frame, rate and 30 ms latency, and
    the same pose of the marker in the camera within the fast mode's corner-noise spread (measured: at most
    1.2 mm laterally and 2.8 mm in depth, 1.1-2 s into the climb over the pad, 27 frames each)."""
    fast, _, _ = _marker_run("fast")
    rendered, delivered, topics = _marker_run("rendered")
    assert {m.marker_id for m in rendered} == {1}
    assert all(m.frame_id == "down_optical_frame" and m.pose is not None and m.dictionary == "DICT_4X4_50"
               for m in rendered)
    assert all(now - t == 30_000 for now, t in delivered)
    assert abs(len(rendered) - len(fast)) <= 2  # both see the marker whole from the same height on
    by_time = {m.t_us: m for m in fast}
    pairs = [(by_time[m.t_us], m) for m in rendered if m.t_us in by_time and m.t_us >= 1_000_000]
    assert len(pairs) >= 25  # 30 Hz over the last second
    d = np.array([np.asarray(r.pose.position) - np.asarray(f.pose.position) for f, r in pairs])
    assert np.all(np.abs(d[:, :2]) < 0.003) and np.all(np.abs(d[:, 2]) < 0.01), np.abs(d).max(axis=0)
    assert "/zed/image/compressed" not in topics  # frames are detected on, not logged


def test_rendered_cameras_must_be_the_vehicles():
    from uavgnc.harness.sensing import SensorRig
    from uavgnc.sim.engine import SimEngine

    engine = SimEngine(load_arena("ldc"), vehicle_spec("rog2"))
    with pytest.raises(ValueError, match="rendered_cameras: vehicle 'rog2' has no camera 'belly'"):
        SensorRig(engine, "rog2", 0, SensingParams(cameras=False, detectors=("markers",), perception="rendered",
                                                   rendered_cameras=("belly",)))
    with pytest.raises(ValueError, match="perception must be one of fast, rendered"):
        SensingParams(perception="photoreal")


def test_rendered_mode_measures_the_coloured_poles_like_the_fast_mode():
    """LDC 2020 (ROG-1 climbing from its start): the yellow pole 11.7 m away seen by the ZED, measured by the HSV
    pole detector on rendered VGA frames and by the geometric fast mode (§4.2.2, eq. 4.5-4.7) on the same frames.
    Once the pole is seen whole (from 1.5 s) both give the height-based distance: azimuth within 1.5 mrad and
    distance within 0.12 m (measured: ≤ 0.97 mrad and ≤ 0.08 m, the fast mode's noise)."""
    def poles(perception: str) -> list:
        got: dict[str, list] = {}
        sensing = SensingParams(cameras=False, point_cloud_rate_hz=0.0, detectors=("poles",), perception=perception,
                                rendered_cameras=("zed",))
        loop = ClosedLoop(load_arena("ldc2020"), vehicle_spec("rog1"), ScriptedFlight(Shape.HOVER),
                          LoopParams(duration_s=3.0), sensing=sensing, seed=1,
                          recorders=(lambda topic, msg: got.setdefault(topic, []).append(msg),))
        loop.run()
        loop.sensors.close()
        return got["/zed/poles"]

    fast, rendered = poles("fast"), poles("rendered")
    assert [m.t_us for m in rendered] == [m.t_us for m in fast] and len(rendered) >= 44  # 15 Hz
    whole = [(f, r) for f, r in zip(fast, rendered, strict=True) if f.t_us >= 1_500_000]
    assert len(whole) >= 21
    for f, r in whole:
        assert r.color == f.color == "yellow" and r.frame_id == "zed_optical_frame" and r.full_height
        assert abs(r.azimuth_rad - f.azimuth_rad) < 1.5e-3 and abs(r.distance_m - f.distance_m) < 0.12
