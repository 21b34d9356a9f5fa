"""GIVEN a process logging to MCAP WHEN it is killed with SIGKILL mid-run THEN the mcap library reads every message
up to its last whole chunk: a prefix, in time order, of what was written, short of at most one chunk's worth.

The child logs a known sequence (step i: an IMU sample with angular rate x = i mrad/s, then odometry at x = i m,
both at t = i ms); the expected messages are derived from that sequence, not from the logger. The bound on what
may be lost is the logger's documented chunk: 1 MiB of Message records (payload + 31 bytes, MCAP spec) or 1 s of
simulated time.
"""

from __future__ import annotations

import io
import itertools
import os
import signal
import struct
import subprocess
import sys
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from uavgnc.core.messages import Imu, Odometry
from uavgnc.io.mcap_log import McapLogger, read_mcap, read_mcap_prefix

CHUNK_BYTES = 1024 * 1024  # the logger's documented chunk size (uncompressed message records)
CHUNK_SPAN_NS = 1_000_000_000  # ... or 1 s of simulated time
MESSAGE_RECORD_OVERHEAD = 31  # MCAP Message record: opcode 1 + length 8 + channel 2 + sequence 4 + 2 times 8
KILL_AFTER_STEPS = 5000  # ≈ 5 chunks of IMU + odometry at 1 kHz
MAGIC = b"\x89MCAP0\r\n"

CHILD = """
import sys
from uavgnc.core.messages import Imu, Odometry
from uavgnc.io.mcap_log import McapLogger
logger = McapLogger(sys.argv[1])
for i in range(10**7):  # until killed
    t_us = i * 1000
    logger.record("/imu", Imu(t_us, [i * 1e-3, 0.0, 0.0], [0.0, 0.0, 9.81]))
    logger.record("/odom", Odometry(t_us, [float(i), 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0] * 3, [0.0] * 3))
    if i % 100 == 0:
        print(i, flush=True)
"""


def _step(i: int) -> list[tuple[str, int, float]]:
    """What step i of the child logs: (topic, log time [ns], the x it carries)."""
    return [("/imu", i * 1_000_000, i * 1e-3), ("/odom", i * 1_000_000, float(i))]


def _seen(messages) -> list[tuple[str, int, float]]:
    """(topic, log time, x) of decoded messages as read_mcap gives them."""
    return [(topic, t_ns, m.angular_velocity.x if topic == "/imu" else m.pose.pose.position.x)
            for topic, _, t_ns, m in messages]


def _killed_run(path: Path) -> int:
    """Run the child on ``path`` until it has logged KILL_AFTER_STEPS steps, SIGKILL it; the last step it reported
    (all steps up to it were recorded; up to 99 more may have been)."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, env=env)
    last = -1
    try:
        for line in iter(child.stdout.readline, ""):
            last = int(line)
            if last >= KILL_AFTER_STEPS:
                break
    finally:
        child.send_signal(signal.SIGKILL)
        out, err = child.communicate(timeout=30)
    assert child.returncode == -signal.SIGKILL, f"child ended by itself ({child.returncode}): {err}"
    assert last >= KILL_AFTER_STEPS, err
    return max([last] + [int(s) for s in out.split()])


def _chunk_message_counts(data: bytes, chunks) -> list[int]:
    """Messages in each chunk (ChunkIndex records) of the MCAP ``data``, as the library's stream reader finds them."""
    counts = []
    for c in chunks:
        raw = data[c.chunk_start_offset: c.chunk_start_offset + c.chunk_length]
        records = StreamReader(io.BytesIO(_closed_with_empty_footer(raw)), skip_magic=True).records
        counts.append(sum(isinstance(r, Message) for r in records))
    return counts


def _closed_with_empty_footer(data: bytes) -> bytes:
    """``data`` (header and whole records) closed the way a writer without a summary would: Footer record
    (opcode 0x02, 20 bytes: summary start 0, summary offset start 0, CRC 0) and the magic."""
    return data + struct.pack("<BQQQI", 0x02, 20, 0, 0, 0) + MAGIC


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
def test_killed_run_keeps_every_message_up_to_its_last_chunk(tmp_path):
    path = tmp_path / "log.mcap"
    last_step = _killed_run(path)
    recorded = 2 * (last_step + 1)  # messages the child had recorded at least
    written = [m for i in range(last_step + 100) for m in _step(i)]  # ... and at most

    with pytest.raises(ValueError, match=r"log\.mcap.*allow_truncated"):
        read_mcap(path)  # the mcap library's reader rejects it as a whole file (no footer)
    prefix = read_mcap_prefix(path)
    assert not prefix.complete
    assert prefix.size_bytes == path.stat().st_size
    assert 0 <= prefix.truncated_bytes < prefix.size_bytes
    seen = _seen(prefix.messages)
    assert seen == written[: len(seen)]  # a prefix, in time order, of what was written
    assert _seen(read_mcap(path, allow_truncated=True)) == seen

    # on disk: whole records (opcode u8, length u64, body), then at most one cut off, whose length is an honest one
    # (a writer streaming chunks leaves 2⁶⁴ − 1 there, which the mcap library rejects: RecordLengthLimitExceeded)
    raw = path.read_bytes()
    assert raw[:8] == MAGIC
    pos = 8
    while pos + 9 <= len(raw):
        _, length = struct.unpack_from("<BQ", raw, pos)
        assert pos + 9 + length <= len(raw) or length < 2 * CHUNK_BYTES, (pos, length)
        pos += 9 + length
    assert pos >= len(raw) - prefix.truncated_bytes

    # lost: at most one chunk's worth, by the sizes of the records the library finds in the file
    data = path.read_bytes()[: prefix.whole_bytes]
    sizes = {}
    for record in StreamReader(io.BytesIO(_closed_with_empty_footer(data))).records:
        if isinstance(record, Message):
            sizes[record.channel_id] = len(record.data) + MESSAGE_RECORD_OVERHEAD
    step_bytes = sum(sizes.values())
    assert len(sizes) == 2
    chunk_steps = min(CHUNK_BYTES // step_bytes + 2, CHUNK_SPAN_NS // 1_000_000 + 2)
    assert len(seen) >= recorded - 2 * chunk_steps, (len(seen), recorded, chunk_steps)
    print(f"killed after {recorded} messages: {len(seen)} read, {prefix.truncated_bytes} bytes cut off")
    assert len(seen) >= 2 * 3 * (CHUNK_BYTES // step_bytes)  # several whole chunks

    # the whole records, closed by a hand-built footer, are a file the library's own reader takes as it is
    with io.BytesIO(_closed_with_empty_footer(data)) as f:
        stock = make_reader(f, decoder_factories=[DecoderFactory()])
        assert _seen((c.topic, s.name, m.log_time, d) for s, c, m, d in stock.iter_decoded_messages()) == seen


@pytest.fixture(scope="module")
def complete_log(tmp_path_factory) -> tuple[Path, list[tuple[str, int, float]]]:
    """2500 steps of the child's sequence (3 chunks), logged and closed in-process."""
    path = tmp_path_factory.mktemp("mcap") / "log.mcap"
    with McapLogger(path) as logger:
        for i in range(2500):
            logger.record("/imu", Imu(i * 1000, [i * 1e-3, 0.0, 0.0], [0.0, 0.0, 9.81]))
            logger.record("/odom", Odometry(i * 1000, [float(i), 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0] * 3,
                                            [0.0] * 3))
    return path, [m for i in range(2500) for m in _step(i)]


def test_complete_file_reads_whole(complete_log):
    path, written = complete_log
    prefix = read_mcap_prefix(path)
    assert prefix.complete and prefix.truncated_bytes == 0 and prefix.whole_bytes == path.stat().st_size
    assert _seen(prefix.messages) == _seen(read_mcap(path)) == written


def test_cut_anywhere_reads_the_messages_of_the_whole_chunks_before_the_cut(complete_log, tmp_path):
    path, written = complete_log
    data = path.read_bytes()
    with path.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) == 3
    cuts = {0, 5, 8, 72, len(data) - 1}  # in the magic, after it, after the header, in the closing magic
    for c in chunks:
        end = c.chunk_start_offset + c.chunk_length
        cuts |= {c.chunk_start_offset + 1, end - 1, end}
    counts = _chunk_message_counts(data, chunks)
    cut_path = tmp_path / "cut.mcap"
    for cut in sorted(cuts):
        cut_path.write_bytes(data[:cut])
        prefix = read_mcap_prefix(cut_path)
        # the messages of the chunks that end at or before the cut; none of the chunk cut
        n = sum(k for c, k in zip(chunks, counts, strict=True) if c.chunk_start_offset + c.chunk_length <= cut)
        assert _seen(prefix.messages) == written[:n], cut
        assert not prefix.complete and prefix.size_bytes == cut
        assert prefix.whole_bytes <= cut


def test_seeking_writers_placeholder_length_is_a_cut_off_record(complete_log, tmp_path):
    """A writer that streams a chunk into the file leaves its length at 2⁶⁴ − 1 until the chunk ends."""
    path, written = complete_log
    with path.open("rb") as f:
        first = make_reader(f).get_summary().chunk_indexes[0]
    first_end = first.chunk_start_offset + first.chunk_length
    data = path.read_bytes()
    (n,) = _chunk_message_counts(data, [first])
    tail = b"\x06" + b"\xff" * 8 + b"\x28\xb5\x2f\xfd partial zstd frame"
    cut = tmp_path / "streamed.mcap"
    cut.write_bytes(data[:first_end] + tail)
    prefix = read_mcap_prefix(cut)
    assert prefix.whole_bytes == first_end and prefix.truncated_bytes == len(tail)
    assert _seen(prefix.messages) == written[:n]


def test_not_an_mcap_file_names_it(tmp_path):
    path = tmp_path / "not.mcap"
    path.write_bytes(b"PK\x03\x04 a zip")
    with pytest.raises(ValueError, match=r"not\.mcap.*not an MCAP file"):
        read_mcap_prefix(path)


def test_low_rate_chunks_end_within_a_second_of_simulated_time(tmp_path):
    """A log of few messages still reaches the file every simulated second (at most 1 s lost to a kill)."""
    path = tmp_path / "slow.mcap"
    with McapLogger(path) as logger:
        for i in range(41):  # 4 Hz for 10 s
            logger.record("/imu", Imu(i * 250_000, [0.0, 0.0, 0.0], [0.0, 0.0, 9.81]))
    with path.open("rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    assert len(chunks) >= 10
    assert all(c.message_end_time - c.message_start_time <= CHUNK_SPAN_NS for c in chunks)
    gaps = [b.message_start_time - a.message_end_time for a, b in itertools.pairwise(chunks)]
    assert all(g == 250_000_000 for g in gaps)
