"""The direct encoders of the control-rate messages write the bytes of the general path (ROS 2 mapping of
io.ros2_convert, then the schema-compiled encoder), which tests/io/test_cdr_encoder.py checks against mcap_ros2:
random messages, frame ids of every length modulo 8 (CDR alignment after strings), NaN and missing fields."""

import math

import numpy as np
import pytest

from uavgnc.core.messages import (
    FlightMode,
    Imu,
    MotorCommands,
    Odometry,
    RadiationType,
    Range,
    RateSetpoint,
    TFMessage,
    TransformStamped,
    VehicleStatus,
)
from uavgnc.io.cdr_encoder import compile_encoder
from uavgnc.io.cdr_fast import FAST_ENCODERS, motors_payload
from uavgnc.io.ros2_convert import to_ros2
from uavgnc.io.ros2_msgdefs import msgdef

_GENERAL = {}


def _general(message):
    datatype, data = to_ros2(message)
    if datatype not in _GENERAL:
        _GENERAL[datatype] = compile_encoder(datatype, msgdef(datatype))
    return datatype, _GENERAL[datatype](data)


def _frame(rng):
    return "f" * int(rng.integers(0, 17))


def _quat(rng):
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def _messages(seed):
    rng = np.random.default_rng(seed)
    t = int(rng.integers(0, 4_000_000_000))
    cov = rng.normal(size=(6, 6)) if rng.random() < 0.5 else None
    twist = rng.normal(size=(6, 6)) if rng.random() < 0.5 else None
    orientation = _quat(rng) if rng.random() < 0.7 else np.full(4, math.nan)
    edges = tuple(TransformStamped(t + k, _frame(rng), _frame(rng), rng.normal(size=3), _quat(rng))
                  for k in range(int(rng.integers(0, 4))))
    return [
        MotorCommands(t, rng.random(int(rng.integers(1, 13)))),
        MotorCommands(t, np.array([0.5, math.nan, 0.1, 0.2])),
        RateSetpoint(t, rng.normal(size=3), rng.normal(size=3), float(rng.random())),
        Imu(t, rng.normal(size=3), rng.normal(size=3) * 9.8, _frame(rng), orientation),
        Odometry(t, rng.normal(size=3), _quat(rng), rng.normal(size=3), rng.normal(size=3), _frame(rng),
                 _frame(rng), cov, twist),
        TFMessage(t, edges),
        Range(t, float(rng.uniform(0.0, 40.0)) if rng.random() < 0.8 else math.inf, 0.05, 40.0, 0.008,
              _frame(rng), RadiationType.INFRARED if rng.random() < 0.5 else RadiationType.ULTRASOUND),
        VehicleStatus(t, FlightMode(rng.choice([m.value for m in FlightMode])), bool(rng.random() < 0.5),
                      bool(rng.random() < 0.5), bool(rng.random() < 0.5), _frame(rng)),
    ]


@pytest.mark.parametrize("seed", range(60))
def test_direct_bytes_are_the_general_paths(seed):
    for message in _messages(seed):
        datatype, payload = FAST_ENCODERS[type(message)]
        expected_type, expected = _general(message)
        assert datatype == expected_type
        assert payload(message) == expected, type(message).__name__


def test_too_many_motors_is_refused_like_the_general_path():
    with pytest.raises(ValueError, match="12 motors"):
        motors_payload(MotorCommands(0, np.zeros(13)))
    with pytest.raises(ValueError, match="12 motors"):
        to_ros2(MotorCommands(0, np.zeros(13)))
