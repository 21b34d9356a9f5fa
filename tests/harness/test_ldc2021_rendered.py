"""The LDC 2021 round in rendered mode (issue 12): the reward string read from a MuJoCo frame by the on-board
reader, and a vision landing on a pad from the down camera's rendered frames through OpenCV's ArUco detector.

Both go through the rendered wiring of the round (``Ldc2021RunParams(perception="rendered")`` →
``SensingParams.perception``), the second flies the pad-landing program of ``mission.pad_landing`` on the
marker-map localization with the down camera rendered (the ZED and the forward camera stay in the fast mode, as
``rendered_cameras`` allows, so the flight stays short); the referee judges the landing on the gear contacts.
"""

from __future__ import annotations

import dataclasses
import logging

import mujoco
import numpy as np
import pytest

from uavgnc.core.detections import TextReading
from uavgnc.core.rotations import rot_z
from uavgnc.harness.ldc2021_referee import Ldc2021Observer, Ldc2021Rules, pads_from_arena
from uavgnc.harness.ldc2021_round import draw_round
from uavgnc.harness.ldc2021_run import Ldc2021RunParams, build_ldc2021_round
from uavgnc.harness.localization_run import LocalizationRunParams, build_marker_localization_run, camera_extrinsics
from uavgnc.harness.reward_camera import READING_TOPIC
from uavgnc.harness.sensing import SensorRig
from uavgnc.io.arena_yaml import load_arena
from uavgnc.mission.companion import ProgramSequence
from uavgnc.mission.pad_landing import LandingPad, PadLanding, Relaunch
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.vehicles import vehicle_spec

DOWN = next(c for c in vehicle_cameras("rog2") if c.name == "down")


@pytest.fixture(autouse=True)
def _quiet_filters():
    logging.getLogger("uavgnc.nav").setLevel(logging.ERROR)
    yield
    logging.getLogger("uavgnc.nav").setLevel(logging.NOTSET)


def _label_centre(data: mujoco.MjData, target) -> np.ndarray:
    """Centre of the label box on the robot's top plate in ``map`` [m] (ground truth, to place the drone)."""
    R_MG = np.asarray(data.geom_xmat[target.geom_id]).reshape(3, 3)
    return np.asarray(data.geom_xpos[target.geom_id]) + target.label_box_local.mean(axis=0) @ R_MG.T


@pytest.mark.parametrize("seed", [0, 3])
def test_the_reward_string_is_read_from_rendered_down_camera_frames(seed):
    """Round ``seed`` built in rendered mode; the drone is put with its down camera 0.62 m above the intruder's
    label, turned 0.7 rad from the robot's heading, and the reward camera node takes its pictures: the digits
    are read by ``perception.RewardReader`` from the MuJoCo frame (the node has no other source in rendered
    mode) and reach the companion the camera's 30 ms later. Expected: the round's drawn reward; digits at most
    f_v · 0.04 m / 0.62 m ≈ 16.4 px tall on the optical axis (f_v = 254 px, the QVGA OpenMV of Table 2.3), the
    smallest as the label's projection through the distorted lens gives it (15.3 px; measured in the image:
    14.2-14.3 px, the ink inside the cell), which the referee's readability model calls readable (≥ 12 px)."""
    arena = load_arena("ldc2021")
    reward = draw_round(arena, seed).reward
    built = build_ldc2021_round(arena, seed, Ldc2021RunParams(perception="rendered", duration_s=60.0))
    loop, node = built.run.loop, built.reward_camera
    try:
        assert built.round.reward == reward and node.rendered
        assert loop.sensors is not None and loop.sensors.rendered_detection_cameras == ("zed", "down", "front")
        (target,) = node.targets
        assert target.text == reward  # the label the world draws is the round's string
        loop.actors.update(0)
        mujoco.mj_kinematics(loop.sim.model, loop.sim.data)
        c = _label_centre(loop.sim.data, target)
        _, robot_yaw = loop.actors.robot_pose(target.robot)
        yaw = robot_yaw + 0.7
        lens_height = 0.62
        p_BC = np.asarray(DOWN.position_m)
        body = c + np.array([0.0, 0.0, lens_height]) - rot_z(yaw) @ p_BC
        loop.sim.reset(body[:2], yaw_rad=yaw, z_m=float(body[2]))
        loop.actors.update(0)  # the reset does not move the robots: put them back where they were drawn
        readings: list[TextReading] = []
        loop.bus.subscribe(READING_TOPIC, readings.append)
        node.step(0)
        assert not readings  # not before the camera's latency
        node.step(DOWN.latency_us)
        assert node.readable_at(0)
        assert readings and readings[0].t_us == 0 and readings[0].frame_id == DOWN.frame_id
        r = readings[0]
        assert r.text == reward and r.confident(0.5), (r.text, r.confidence)
        # the digit heights the image shows against the projection of the label's digit cells (referee's model)
        projected = node.view.assess(target).min_digit_height_px
        assert 12.0 <= r.min_digit_height_px <= DOWN.K[1, 1] * 0.04 / lens_height
        assert r.min_digit_height_px == pytest.approx(projected, rel=0.1)
    finally:
        built.ground_station.close()
        node.close()
        if loop.sensors is not None:
            loop.sensors.close()


def test_lands_on_pad_5_from_rendered_down_camera_detections():
    """ROG-2 rests on the floor 1 m from pad 5 (−1.2, 1.0) of the LDC 2021 arena, takes off to 1.5 m (the pad
    in the down camera's view), and the pad-landing program aligns on the marker found by OpenCV's ArUco
    detector in the rendered QVGA frames (IPPE PnP), descends with the pad tracked, lands and disarms.

    The referee sees a valid landing (every gear contact inside the 1 × 1 m square, disarmed, at rest). Measured:
    the mean contact point 2.7 cm from the pad centre for seed 0 (2.2 cm for seeds 1 and 2, 2.8 cm on pad 6;
    the fast mode on the same flight: 2.6 cm), 158 detections used, touchdown 13.4 s after the start. The bound
    is the fast-mode landing tests' 8 cm (≈ 3 × the worst measured), well inside the 0.5 m − foot span left by
    the square."""
    arena = load_arena("ldc2021")
    start = (-0.4, 1.6)  # 1.0 m from the pad, 0.65 m from box b4's edge
    arena = dataclasses.replace(arena, start_position=(*start, 0.0))
    spec = arena.pad("5")
    pad = LandingPad(float(spec.center_xy[0]), float(spec.center_xy[1]), spec.z + spec.thickness_m, 5,
                     spec.marker_size_m, spec.size)
    landing = PadLanding(pad, 1.5, [SensorRig.detections_topic("down", "markers")], camera_extrinsics("rog2"),
                         rest_height_m=-vehicle_spec("rog2").layout().foot_bottom_z)
    params = LocalizationRunParams(vehicle="rog2", duration_s=30.0, seed=0, perception="rendered",
                                   rendered_cameras=("down",))
    run = build_marker_localization_run(arena, params, ProgramSequence([Relaunch(1.5), landing]))
    rig = run.loop.sensors
    assert rig is not None and rig.rendered_detection_cameras == ("down",)
    observer = Ldc2021Observer(run.loop, pads_from_arena(arena), "1234567890",
                               Ldc2021Rules(landings_before_picture_count=True))  # no picture in this flight
    try:
        result = run.run()
    finally:
        rig.close()
    assert not result.crashed
    assert landing.done, landing.reason
    sheet = observer.score_sheet(result)
    assert sheet.landings_attempted == sheet.landings_valid == 1
    (record,) = sheet.landings
    assert record.pad == "5" and record.valid and record.points == 5
    assert np.hypot(*record.offset_xy_m) < 0.08, record.offset_xy_m
    r = landing.report
    assert r.aborts == 0 and r.touchdown == "landed" and r.detections_used >= 50
    # every down-camera detection came from a rendered frame at the OpenMV's 30 Hz
    assert rig.detected_frames["down"] == pytest.approx(30 * result.simulated_s, abs=2)
