"""GIVEN the LDC 2021 world with the intruder's label WHEN a camera looks at it THEN sim.label_view's digit
heights are f_v·h/Z (a camera straight above, by hand), the motion blur is f·ω·T_exp for a known turn rate,
f·v·T_exp/Z for a known translation, a box in between or a label outside the image makes it unreadable, and the
fast-mode reader misreads digits at the stated rate."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from uavgnc.core.reward_label import REWARD_LABEL
from uavgnc.io.arena_yaml import load_arena
from uavgnc.sim.actors import WorldActors
from uavgnc.sim.camera_specs import vehicle_cameras
from uavgnc.sim.engine import SimEngine
from uavgnc.sim.label_view import LabelView, MisreadModel, VirtualRewardReader, robot_velocity
from uavgnc.sim.vehicles import vehicle_spec
from uavgnc.sim.virtual_view import VirtualView

STILL = (np.zeros(3), np.zeros(3))


@pytest.fixture(scope="module")
def world():
    arena = load_arena("ldc2021")
    e = SimEngine(arena, vehicle_spec("rog2"))
    actors = WorldActors(e.model, e.data, arena, np.random.default_rng(3))
    # an undistorted down camera, so that the hand formulas are exact
    cam = next(c for c in vehicle_cameras("rog2") if c.name == "down").with_(resolution="VGA",
                                                                             distortion=(0.0,) * 5)
    return e, actors, cam


def _above(world, z_m, dx_m=0.0):
    """The vehicle level, its down lens straight above the intruder's label centre (+ dx_m east)."""
    e, actors, cam = world
    e.reset((0.0, 0.0), z_m=z_m)
    actors.update(0)
    lv = LabelView(VirtualView(e.model, e.data, cam), e.arena, exposure_s=0.01)
    t = lv.target("c")
    mujoco.mj_kinematics(e.model, e.data)
    R_MG = e.data.geom_xmat[t.geom_id].reshape(3, 3)
    centre = e.data.geom_xpos[t.geom_id] + R_MG @ t.label_box_local.mean(axis=0)
    e.reset(centre[:2] - np.array(cam.position_m[:2]) + [dx_m, 0.0], z_m=z_m)
    actors.update(0)
    lv.view.update()
    p_MC, R_MC = lv.view.pose_in_map()
    return lv, t, centre, p_MC, R_MC


def test_digit_height_is_f_h_over_z_straight_above(world):
    lv, _, centre, p_MC, R_MC = _above(world, 1.2)
    np.testing.assert_allclose(R_MC[:, 2], [0, 0, -1], atol=1e-9)  # looking straight down
    Z = p_MC[2] - centre[2]  # lens above the plate's top face
    s = lv.assess("c", camera_velocity=STILL)
    # the digits' up direction (the plate's y axis, turned by the robot's yaw) in the image: (e_x, e_y);
    # a digit h tall at depth Z spans h/Z · (f_u e_x, f_v e_y) pixels (f_u ≠ f_v for this camera)
    e = R_MC.T @ world[0].data.geom_xmat[lv.target("c").geom_id].reshape(3, 3)[:, 1]
    assert abs(e[2]) < 1e-9
    f_e = math.hypot(lv.view.K[0, 0] * e[0], lv.view.K[1, 1] * e[1])
    np.testing.assert_allclose(s.digit_heights_px, f_e * 0.04 / Z, rtol=1e-9)
    assert s.readable and s.inside and s.unoccluded and s.facing and s.blur_px == 0.0
    assert s.stroke_px == pytest.approx(f_e * REWARD_LABEL.stroke_m / Z)
    # higher up the digits shrink below 12 px: f · 0.04 / Z < 12 for Z > f · 0.04 / 12
    far = _above(world, 0.12 + 1.05 * f_e * 0.04 / 12)[0].assess("c", camera_velocity=STILL)
    assert far.inside and far.min_digit_height_px < 12 and not far.readable and far.reason == "digits too small"


def test_blur_from_a_turn_rate_and_from_a_translation(world):
    lv, _, centre, p_MC, R_MC = _above(world, 1.0)
    Z, f = p_MC[2] - centre[2], lv.view.K[1, 1]
    omega, T = 0.5, lv.exposure_s  # [rad/s] about the optical x axis
    s = lv.assess("c", camera_velocity=(np.zeros(3), omega * R_MC[:, 0]))
    # image points off the axis move a little faster: f ω (1 + y²), y ≤ 0.1 m / Z here
    assert f * omega * T <= s.blur_px <= f * omega * T * (1 + (0.12 / Z) ** 2)
    v, f_u = 0.3, lv.view.K[0, 0]  # [m/s] the camera sliding along the optical x axis: every point moves f_u v T / Z
    s = lv.assess("c", camera_velocity=(v * R_MC[:, 0], np.zeros(3)))
    assert s.blur_px == pytest.approx(f_u * v * T / Z, rel=1e-9)
    # the robot driving under a still camera blurs the same way
    s = lv.assess("c", camera_velocity=STILL, target_velocity=-v * R_MC[:, 0])
    assert s.blur_px == pytest.approx(f_u * v * T / Z, rel=1e-9)
    # a fast turn blurs more than one stroke: unreadable
    fast = lv.assess("c", camera_velocity=(np.zeros(3), 3.0 * R_MC[:, 0]))
    assert fast.blur_px > fast.stroke_px and not fast.readable and fast.reason == "motion blur"
    assert np.linalg.norm(robot_velocity(world[1], "c")) == pytest.approx(0.3)


def test_camera_twist_from_mujoco(world):
    e, _, _ = world
    lv, _, _, p_MC, _ = _above(world, 1.0)
    e.data.qvel[:3] = (0.2, -0.1, 0.05)  # free joint: world linear velocity of the body origin ...
    e.data.qvel[3:6] = (0.0, 0.0, 0.7)  # ... and body-frame angular velocity (yaw rate)
    v_C, w_C = lv.camera_twist()
    r = p_MC - e.data.xpos[lv.view.body_id]
    np.testing.assert_allclose(w_C, [0, 0, 0.7], atol=1e-12)
    np.testing.assert_allclose(v_C, np.array([0.2, -0.1, 0.05]) + np.cross([0, 0, 0.7], r), atol=1e-12)
    e.data.qvel[:] = 0.0


def test_occluding_box_and_outside_image(world):
    e, actors, _ = world
    lv, _, centre, _, _ = _above(world, 1.2)
    assert lv.assess("c", camera_velocity=STILL).readable
    body = mujoco.mj_name2id(e.model, mujoco.mjtObj.mjOBJ_BODY, "robot:a")
    k = e.model.body_mocapid[body]
    e.data.mocap_pos[k] = (centre[0] + 0.05, centre[1], 0.6)  # robot a hovering between lens and label
    s = lv.assess("c", camera_velocity=STILL)
    assert s.inside and not s.unoccluded and not s.readable and s.reason == "occluded"
    actors.update(0)  # robot a back on the floor
    s = _above(world, 1.2, dx_m=1.5)[0].assess("c", camera_velocity=STILL)  # label beyond the image edge
    assert not s.inside and not s.readable and s.reason == "not wholly inside the image"


def test_virtual_reader_misread_rate_and_confidence(world):
    lv, t, _, _, _ = _above(world, 1.0)
    model = MisreadModel(p_floor=0.05, p_min_height=0.05, blur_gain=0.0)  # a flat 5 % per digit
    reader = VirtualRewardReader(lv, np.random.default_rng(9), model)
    wrong = conf_right = conf_wrong = 0.0
    n = 400
    for i in range(n):
        r = reader.read(i, camera_velocity=STILL)
        assert r is not None and len(r.text) == 10 and r.marker_id == 23
        bad = np.array([a != b for a, b in zip(r.text, t.text, strict=True)])
        wrong += bad.sum()
        conf_right += r.confidence[~bad].sum()
        conf_wrong += r.confidence[bad].sum()
    assert wrong / (10 * n) == pytest.approx(0.05, abs=3 * math.sqrt(0.05 * 0.95 / (10 * n)))
    assert conf_right / (10 * n - wrong) == pytest.approx(0.95)  # 1 − p for a right digit
    assert conf_wrong / wrong == pytest.approx(0.95 / 2, abs=0.06)  # U(0, 1)(1 − p) for a misread one
    # the stated default: 2 % at 12 px, falling by e every 4 px, plus 0.1 (blur / stroke)^2
    p = MisreadModel().p_error([12.0, 16.0], 0.5, 1.0)
    np.testing.assert_allclose(p, [0.02 + 0.025, 0.001 + 0.019 / math.e + 0.025])
    far = _above(world, 2.5)[0]
    assert VirtualRewardReader(far, np.random.default_rng(0)).read(0, camera_velocity=STILL) is None
