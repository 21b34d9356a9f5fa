"""The compiled CDR encoders write, for every logged type, exactly the bytes of ``mcap_ros2``'s dynamic
encoder (an independent implementation of the same ROS 2 wire format), and fill missing fields with the
definition's defaults as it does."""

import math

import numpy as np
import pytest
from mcap_ros2._dynamic import serialize_dynamic
from test_mcap_log import SAMPLES

from uavgnc.io.cdr_encoder import compile_encoder, parse_msgdef
from uavgnc.io.ros2_convert import to_ros2
from uavgnc.io.ros2_msgdefs import MSGDEFS


def reference(datatype: str, data: dict) -> bytes:
    return serialize_dynamic(datatype, MSGDEFS[datatype])[datatype](data)


@pytest.mark.parametrize("topic", sorted(SAMPLES))
def test_every_logged_message_encodes_to_the_reference_bytes(topic):
    datatype, data = to_ros2(SAMPLES[topic])
    assert compile_encoder(datatype, MSGDEFS[datatype])(data) == reference(datatype, data)


@pytest.mark.parametrize("datatype", sorted(MSGDEFS))
def test_every_schema_compiles_and_encodes_an_empty_message_like_the_reference(datatype):
    assert compile_encoder(datatype, MSGDEFS[datatype])({}) == reference(datatype, {})


def test_alignment_after_strings_of_every_length_and_sequences():
    # a string of n bytes shifts everything after it: the float64s that follow are re-aligned each time
    for n in range(9):
        data = {"header": {"stamp": {"sec": 1, "nanosec": 2}, "frame_id": "x" * n}, "child_frame_id": "y" * (n + 1),
                "pose": {"pose": {"position": {"x": 1.5, "y": -2.0, "z": math.pi}}, "covariance": list(range(36))}}
        dt = "nav_msgs/msg/Odometry"
        assert compile_encoder(dt, MSGDEFS[dt])(data) == reference(dt, data)
    dt = "sensor_msgs/msg/CompressedImage"
    data = {"header": {"frame_id": "cam"}, "format": "jpeg", "data": bytes(range(7))}
    assert compile_encoder(dt, MSGDEFS[dt])(data) == reference(dt, data)
    dt = "px4_msgs/msg/ActuatorMotors"
    data = {"timestamp": 7, "control": np.arange(12, dtype=np.float32).tolist()}
    assert compile_encoder(dt, MSGDEFS[dt])(data) == reference(dt, data)


def test_parser_reads_arrays_defaults_and_skips_constants():
    text = "uint8 A=3\nfloat64 x 0.5\nint32[3] fixed\nstring[<=4] names\nstring<=8 label\nstd_msgs/Header h\n"
    (fields,) = parse_msgdef("pkg/msg/T", text).values()
    assert [(f.type, f.array, f.length, f.name, f.default) for f in fields] == [
        ("float64", None, 0, "x", 0.5), ("int32", "fixed", 3, "fixed", None), ("string", "sequence", 0, "names", None),
        ("string", None, 0, "label", None), ("std_msgs/Header", None, 0, "h", None)]
