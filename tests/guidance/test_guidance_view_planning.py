"""View planning on a known map: face samples, the camera's visibility rule, and the greedy set cover."""

import math

import numpy as np
import pytest

from uavgnc.guidance.view_planning import (
    ViewCamera,
    ViewPlanParams,
    face_samples,
    plan_views,
    visible_samples,
)

LOWER, UPPER = (-5.0, -5.0, 0.0), (5.0, 5.0, 3.0)
BOX = (-0.5, -0.5, 0.0, 0.5, 0.5, 1.0)  # a 1 m cube on the floor at the origin
LEVEL = ViewCamera(pitch_down_rad=0.0, fov_margin_rad=0.0)


def test_face_samples_skip_the_floor_the_bounds_and_faces_against_another_box():
    s = face_samples([BOX], LOWER, UPPER, 0.25)
    assert len(s) == 5 * 16  # four sides and the top, 4 × 4 samples each; the bottom is on the floor
    assert sorted(set(s.face)) == ["+x", "+y", "+z", "-x", "-y"]
    np.testing.assert_allclose(np.linalg.norm(s.normals, axis=1), 1.0)
    # a second cube against the first one's +x face: the shared faces are gone
    twin = face_samples([BOX, (0.5, -0.5, 0.0, 1.5, 0.5, 1.0)], LOWER, UPPER, 0.25)
    assert len(twin) == 2 * 5 * 16 - 2 * 16
    # a box reaching the ceiling has no top; one against a side bound loses that face
    tall = face_samples([(-0.5, -0.5, 0.0, 0.5, 0.5, 3.0)], LOWER, UPPER, 0.25)
    assert "+z" not in tall.face and len(tall) == 4 * 4 * 12
    corner = face_samples([(-5.0, -0.5, 0.0, -4.0, 0.5, 1.0)], LOWER, UPPER, 0.25)
    assert "-x" not in corner.face and len(corner) == 4 * 16


def test_a_level_camera_sees_the_face_it_looks_at_and_nothing_behind_it():
    s = face_samples([BOX], LOWER, UPPER, 0.25)
    pos = [(-2.5, 0.0, 0.5)]  # 2 m west of the -x face, at mid-height
    seen = visible_samples(pos, [0.0, math.pi], s, [BOX], LEVEL)
    facing, away = seen[0, 0], seen[0, 1]
    assert not away.any()
    faces = {s.face[i] for i in np.flatnonzero(facing)}
    assert faces == {"-x"}  # the top is seen edge-on (incidence 90°), the sides face away
    assert facing.sum() == 16


def test_visibility_respects_range_incidence_field_of_view_and_occlusion():
    s = face_samples([BOX], LOWER, UPPER, 0.25)
    west = np.array([s.face[i] == "-x" for i in range(len(s))])
    far = ViewCamera(pitch_down_rad=0.0, fov_margin_rad=0.0, max_range_m=1.5)
    assert not visible_samples([(-2.5, 0.0, 0.5)], [0.0], s, [BOX], far).any()  # 2 m away, beyond 1.5 m
    # from far off to the side the face is seen at a grazing angle: only with a wide incidence limit
    oblique = [(-1.0, -2.5, 0.5)]
    yaw = [math.atan2(2.5, 0.5)]
    wide = ViewCamera(pitch_down_rad=0.0, fov_margin_rad=0.0, max_incidence_rad=math.radians(85.0))
    narrow = ViewCamera(pitch_down_rad=0.0, fov_margin_rad=0.0, max_incidence_rad=math.radians(60.0))
    assert (visible_samples(oblique, yaw, s, [BOX], wide)[0, 0] & west).sum() > 0
    assert (visible_samples(oblique, yaw, s, [BOX], narrow)[0, 0] & west).sum() == 0
    # a narrow camera sees only the middle of the face
    slim = ViewCamera(hfov_rad=math.radians(10.0), vfov_rad=math.radians(10.0), pitch_down_rad=0.0,
                      fov_margin_rad=0.0)
    middle = visible_samples([(-2.5, 0.0, 0.5)], [0.0], s, [BOX], slim)[0, 0]
    assert 0 < middle.sum() <= 4
    # a wall between the camera and the face hides it
    wall = (-1.6, -2.0, 0.0, -1.5, 2.0, 2.0)
    assert not visible_samples([(-2.5, 0.0, 0.5)], [0.0], s, [BOX, wall], LEVEL)[0, 0, west].any()


def test_the_views_around_a_cube_cover_its_five_faces_and_look_at_it():
    s = face_samples([BOX], LOWER, UPPER, 0.25)
    g = np.arange(-3.0, 3.01, 0.5)
    xy = np.array([(x, y) for x in g for y in g if max(abs(x), abs(y)) > 1.0])
    pos = np.vstack([np.column_stack([xy, np.full(len(xy), z)]) for z in (0.5, 2.0)])
    yaws = np.arange(8) * math.pi / 4
    plan = plan_views(pos, yaws, s, [BOX], ViewCamera(), ViewPlanParams(coverage_goal=1.0, min_gain=1))
    assert plan.coverable_share == 1.0 and plan.coverage == 1.0
    assert 2 <= len(plan.views) <= 4  # corner views see two sides each at 45° incidence
    assert sum(plan.gains) == len(s) and list(plan.gains) == sorted(plan.gains, reverse=True)
    for x, y, _, yaw in plan.views:  # every view looks at the cube within half the field of view
        bearing = math.atan2(-y, -x)
        assert abs(math.remainder(bearing - yaw, 2 * math.pi)) < math.radians(45.0)
    # already-seen samples are not paid for again: with the top seen, the views only cover the sides
    top = np.array([f == "+z" for f in s.face])
    rest = plan_views(pos, yaws, s, [BOX], ViewCamera(), ViewPlanParams(coverage_goal=1.0, min_gain=1),
                      already_seen=top)
    assert sum(rest.gains) == len(s) - int(top.sum())


def test_lazy_greedy_takes_the_same_views_as_the_plain_greedy():
    rng = np.random.default_rng(3)
    boxes = [(-3.0, -2.0, 0.0, -1.5, 1.0, 2.0), (1.0, -1.0, 0.0, 2.0, 2.5, 1.2), (-0.5, 2.5, 0.0, 0.5, 3.5, 2.6)]
    s = face_samples(boxes, LOWER, UPPER, 0.3)
    pos = np.column_stack([rng.uniform(-4.5, 4.5, (60, 2)), rng.choice([0.8, 1.6, 2.4], 60)])
    yaws = np.arange(6) * math.pi / 3
    params = ViewPlanParams(coverage_goal=1.0, min_gain=1)
    plan = plan_views(pos, yaws, s, boxes, ViewCamera(), params)
    seen = visible_samples(pos, yaws, s, boxes, ViewCamera()).reshape(-1, len(s))
    covered = np.zeros(len(s), bool)
    gains = []
    while True:
        gain = (seen & ~covered).sum(axis=1)
        k = int(np.argmax(gain))
        if gain[k] < 1:
            break
        gains.append(int(gain[k]))
        covered |= seen[k]
        np.testing.assert_allclose(plan.views[len(gains) - 1], [*pos[k // len(yaws)], yaws[k % len(yaws)]])
    assert tuple(gains) == plan.gains
    assert plan.coverable.sum() == covered.sum()


def test_bad_parameters_are_named():
    with pytest.raises(ValueError, match="min_range_m"):
        ViewCamera(min_range_m=5.0, max_range_m=4.0)
    with pytest.raises(ValueError, match="fov_margin_rad"):
        ViewCamera(fov_margin_rad=1.0)
    with pytest.raises(ValueError, match="coverage_goal"):
        ViewPlanParams(coverage_goal=1.5)


def test_an_arena_without_boxes_needs_no_views():
    """No box, no face to see (FlyART): no view is planned and the coverage is complete, instead of a reshape
    error (issue 14: ``sim localization --arena flyart``)."""
    empty = face_samples([], LOWER, UPPER, 0.25)
    plan = plan_views(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]), np.array([0.0, math.pi]), empty, [])
    assert len(empty) == 0 and plan.views.shape == (0, 4) and plan.gains == ()
    assert plan.coverage == 1.0 and plan.coverable_share == 1.0
