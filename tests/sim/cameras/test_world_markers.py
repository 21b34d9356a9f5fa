"""World content: robots, ArUco 15 on a building, the carrier's marker and the PTZ render and decode; bad
content is refused with the field named."""

import math

import mujoco
import numpy as np
import pytest
from cam_helpers import camera, detect_aruco, engine

from uavgnc.io.arena_yaml import ArenaFileError, load_arena
from uavgnc.sim.actors import WorldActors
from uavgnc.sim.arena import ArenaSpec, Pad
from uavgnc.sim.content import GroundRobot, WallMarker, carrier_state
from uavgnc.sim.markers import marker_texture
from uavgnc.sim.ptz import PtzCamera
from uavgnc.sim.spec_checks import SpecError


def test_builtin_content_of_the_three_editions():
    a21, a22, a20 = load_arena("ldc2021"), load_arena("ldc2022"), load_arena("ldc2020")
    assert [r.marker for r in a21.robots] == ["aruco:21", "aruco:22", "aruco:23"]
    assert all(r.radius_m == 0.175 and r.marker_size_m == 0.19 and r.speed_m_s == 0.3 for r in a21.robots)
    assert len(a21.robots[2].label) == 10 and a21.ptz.position_m == (9.8, -4.8, 2.8)
    assert [r.marker for r in a22.robots] == ["aruco:21"] and a22.wall_markers[0].marker == "aruco:15"
    assert a22.wall_markers[0].marker_size_m == 0.15 and a22.ptz is not None
    assert not a20.robots and a20.ptz is None
    c = load_arena("aaal").carrier
    assert (c.trajectory, c.radius_m, c.omega_rad_s, c.center_m, c.marker_size_m) == ("circle", 1.0, 0.2,
                                                                                       (0.0, 0.0, 1.0), 0.19)


def test_robot_marker_seen_from_above():
    e = engine("ldc2022")
    actors = WorldActors(e.model, e.data, e.arena, np.random.default_rng(3))
    xy, _ = actors.robot_pose("r21")
    e.reset(xy - np.array([0.03, 0.0]), yaw_rad=0.0, z_m=1.3)
    with camera(e, "down") as cam:
        assert 21 in detect_aruco(cam.render(0).rgb.data)


def test_aruco_15_on_the_building_side_seen_by_the_forward_camera():
    e = engine("ldc2022", "rog3")
    w = e.arena.wall_markers[0]
    b = e.arena.box(w.box)
    e.reset((b.center_xy[0], b.xy_min[1] - 1.2), yaw_rad=math.pi / 2, z_m=1.25)  # facing the south side
    with camera(e, "front") as cam:
        assert 15 in detect_aruco(cam.render(0).rgb.data)


def test_carrier_marker_from_the_follower_camera():
    e = engine("aaal", "antx")
    actors = WorldActors(e.model, e.data, e.arena, np.random.default_rng(0))
    p, _ = carrier_state(e.arena.carrier, 2.0)
    e.reset(p[:2], yaw_rad=0.0, z_m=p[2] + 0.8)  # a reset puts the actors back to their model pose ...
    actors.update(2_000_000)  # ... so move them after it
    with camera(e, "down") as cam:
        assert 0 in detect_aruco(cam.render(0).rgb.data)
    mujoco.mj_kinematics(e.model, e.data)
    body = mujoco.mj_name2id(e.model, mujoco.mjtObj.mjOBJ_BODY, "carrier")
    np.testing.assert_allclose(e.data.xpos[body], p, atol=1e-9)
    np.testing.assert_allclose(actors.carrier_pose()[0], p)


def test_ptz_points_at_a_pad_and_zooms():
    e = engine("ldc2021")
    ptz = PtzCamera(e.model, e.data, e.arena.ptz)
    target = np.array([*e.arena.pad("9").center_xy, 0.0])
    d = target - np.array(ptz.spec.position_m)
    ptz.point(math.atan2(d[1], d[0]), math.atan2(-d[2], math.hypot(d[0], d[1])), zoom=1.0)
    with ptz.renderer() as cam:
        wide = cam.render(0)
        ptz.point(ptz.pan_rad, ptz.tilt_rad, zoom=3.0)
        tele = cam.render(1)
    assert wide.rgb.data.shape == (720, 1280, 3) and wide.rgb.data.std() > 5  # ARENAS.md: 1280 × 720
    np.testing.assert_allclose(tele.info.K[0, 0], 3 * wide.info.K[0, 0])
    assert ptz.fov_rad[0] == pytest.approx(2 * math.atan(math.tan(math.radians(30)) / 3))
    a, b = detect_aruco(wide.rgb.data)[9], detect_aruco(tele.rgb.data)[9]
    assert np.hypot(*(b.mean(axis=0) - [639.5, 359.5])) < 15  # pointed at it
    side = [np.linalg.norm(c[1] - c[0]) + np.linalg.norm(c[2] - c[1]) for c in (a, b)]
    assert side[1] / side[0] == pytest.approx(3.0, rel=0.05)


def test_marker_texture_is_opencv_marker_on_its_background():
    img = marker_texture("aruco:7", 0.5, (1.0, 1.0), (0.0, 0.85, 0.9))
    assert img.shape[0] == img.shape[1] and img[2, 2].tolist() == [0, 217, 230]
    assert detect_aruco(img).keys() == {7}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pads": (Pad("p", (0.0, 0.0), marker="aruco:77"),)}, r"pads\[0\]\.marker ArUco id 77 is outside"),
        ({"pads": (Pad("p", (0.0, 0.0), marker="qrcode:x"),)}, r"pads\[0\]\.marker marker must be"),
        ({"pads": (Pad("p", (0.0, 0.0), marker="aruco:3"),), "robots": (GroundRobot("r", (2, 2), (4, 4),
                                                                                   "aruco:3"),)},
         r"robots\[0\]\.marker is also on pads\[0\]"),
        ({"robots": (GroundRobot("r", (9.0, 0.0), (11.0, 2.0)),)}, r"robots\[0\]\.region_min_xy puts the region"),
        ({"wall_markers": (WallMarker("w", "zz"),)}, r"wall_markers\[0\]\.box names no box"),
        ({"aruco_dictionary": "DICT_9X9_1"}, "aruco_dictionary must be an OpenCV dictionary"),
    ],
)
def test_bad_content_names_the_field(kwargs, match):
    with pytest.raises(SpecError, match=match):
        ArenaSpec("x", (20.0, 10.0, 3.0), **kwargs)


def test_robot_region_must_hold_the_robot():
    with pytest.raises(SpecError, match="region_max_xy must leave room"):
        GroundRobot("r", (0.0, 0.0), (0.3, 2.0))


def test_content_in_files_and_errors_naming_the_file(tmp_path):
    path = tmp_path / "a.yaml"
    path.write_text("base: ldc2022\nname: mine\ncarrier: {trajectory: line, line_end_xy: [3.0, 0.0]}\n"
                    "robots:\n  - {name: r, region_min_xy: [-4.5, -1.8], region_max_xy: [2.0, 0.0], speed_m_s: 0.5}\n")
    a = load_arena(path)
    assert a.carrier.trajectory == "line" and a.robots[0].speed_m_s == 0.5 and a.wall_markers
    path.write_text("base: ldc2022\nname: mine\nrobots:\n  - {name: r, region_min_xy: [0, 0], region_max_xy: [1, 1],"
                    " sped: 1}\n")
    with pytest.raises(ArenaFileError, match=r"a\.yaml: robots\[0\]: unknown key 'sped'"):
        load_arena(path)
    path.write_text("base: ldc\nname: mine\nptz: {resolution: XGA}\n")
    with pytest.raises(ArenaFileError, match=r"ptz\.resolution must be one of"):
        load_arena(path)
