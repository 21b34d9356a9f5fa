"""The PTZ spec's pan defaults follow its pole: from any corner it looks at the field centre (an arena file
that moves the pole need not restate the pan)."""

import math

import pytest

from uavgnc.sim.content import PtzSpec


@pytest.mark.parametrize("xy", [(9.8, -4.8), (-9.8, 4.8), (0.0, -4.8), (-9.8, -4.8)])
def test_default_pan_points_at_the_field_centre(xy):
    s = PtzSpec(position_m=(*xy, 2.8))
    to_centre = (-xy[0] / math.hypot(*xy), -xy[1] / math.hypot(*xy))
    for pan in (s.pan_rad, s.pan_home_rad):
        assert math.cos(pan) * to_centre[0] + math.sin(pan) * to_centre[1] == pytest.approx(1.0, abs=1e-12)


def test_explicit_pan_is_kept():
    s = PtzSpec(position_m=(0.0, -4.8, 2.8), pan_rad=0.3, pan_home_rad=1.0)
    assert (s.pan_rad, s.pan_home_rad) == (0.3, 1.0)
