"""MCAP log of bus messages with ROS 2 (``ros2msg``/CDR) schemas, readable by Foxglove and ``ros2 bag``.

Usage::

    with McapLogger(run.log_mcap) as logger:
        bus.add_recorder(logger.record)
        ...  # run

Each datatype's schema is registered once; each topic gets one channel; every message is written with
``log_time = publish_time = t_us · 1000`` ns (simulation time since the start of the run). Payloads are
serialised by the per-type encoders that ``io.cdr_encoder`` compiles from the schemas (the same bytes as
``mcap_ros2``'s dynamic encoder, ≈ 20× faster), or for the control-rate types (motors, rate set-points, IMU,
odometry, TF) by the direct encoders of ``io.cdr_fast`` (the same bytes again, ≈ 3× faster still). The file is
written by foxglove-sdk's MCAP writer (Rust: 0.9 µs a message with compression against 4.8 µs for ``mcap``'s
Python writer, issue 13) with the ``ros2`` profile and zstd-compressed chunks of 1 MiB, in a
``foxglove.Context`` of its own so that loggers never see each other's
channels. Compression stays on the calling thread (``compression_threads=0``): a run uses one core.

A run killed outright (SIGKILL, a crash, the OOM killer) keeps everything but its last chunk: the file on disk is
at all times the header and whole records, then at most one record cut off. The writer never seeks back
(``disable_seeking``: each chunk is compressed in memory and written whole, with its final length, instead of
streaming into the file behind a placeholder length of 2⁶⁴ − 1 that readers reject as
``RecordLengthLimitExceeded``), and the logger ends the chunk and flushes it to the operating system itself
(``MCAPWriter.flush``) once it holds 1 MiB of messages or a message comes 1 s of simulated time after the last
chunk's end, so at most ≈ 1 s of simulated time is lost. Such a file has no summary or footer, and the ``mcap``
library's readers stop on it with an error (``make_reader`` looks for the footer first; its linear reader fails
on the cut-off record); ``read_mcap_prefix`` (or ``read_mcap(path, allow_truncated=True)``) reads its whole
records with the library's reader and says how many bytes were cut off.
"""

from __future__ import annotations

import io
import os
import struct
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import foxglove
from foxglove.mcap import MCAPWriteOptions
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.reader import NonSeekingReader, make_reader
from mcap.stream_reader import CRCValidationError
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap_ros2.decoder import DecoderFactory

from uavgnc.io.cdr_encoder import Encoder, compile_encoder
from uavgnc.io.cdr_fast import FAST_ENCODERS
from uavgnc.io.ros2_convert import to_ros2
from uavgnc.io.ros2_msgdefs import msgdef

_CHUNK_BYTES = 1024 * 1024  # a chunk ends once its messages take this many bytes uncompressed ...
_CHUNK_SPAN_US = 1_000_000  # ... or once a message is this much simulated time after the last chunk's end
_MESSAGE_RECORD_BYTES = 31  # a Message record besides its payload: opcode, length, channel, sequence, two times
_MAGIC = b"\x89MCAP0\r\n"
_RECORD_HEAD = struct.Struct("<BQ")  # every record: opcode (u8), length of what follows (u64)


class McapLogger:
    """Writes bus messages to an MCAP file; ``record(topic, message)`` is a ``TopicBus`` recorder.

    ``path`` is the output file (its parent folder must exist; an existing file is replaced). ``close()`` (or
    leaving the ``with`` block) writes the summary; recording after that raises RuntimeError. ``counts`` gives
    messages per topic.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.parent.is_dir():
            raise FileNotFoundError(f"McapLogger: no folder {self.path.parent} for {self.path.name}")
        self._context = foxglove.Context()
        # Chunks end where record() says (chunk_size=None), are compressed in memory and written whole
        # (disable_seeking): see the module docstring.
        options = MCAPWriteOptions(profile=Profile.ROS2, chunk_size=None, compression_threads=0, disable_seeking=True)
        self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self._context,
                                          writer_options=options)
        self._writer.flush()  # the header on disk from the start: a run killed before its first chunk is valid too
        self._chunk_bytes = 0  # message bytes (uncompressed) in the chunk being built
        self._chunk_due_us = _CHUNK_SPAN_US  # the chunk ends at a message this late (runs start at t = 0)
        self._schemas: dict[str, tuple[foxglove.Schema, Encoder]] = {}  # datatype → (schema, its encoder)
        # topic → (channel, message → CDR payload)
        self._channels: dict[str, tuple[foxglove.Channel, Callable[[Any], bytes]]] = {}
        self.counts: dict[str, int] = {}
        self._closed = False

    def record(self, topic: str, message: Any) -> None:
        """Convert ``message`` (TypeError if its type has no ROS 2 conversion) and write it on ``topic``."""
        if self._closed:
            raise RuntimeError(f"McapLogger({self.path}) is closed")
        t_us = int(message.t_us)
        if t_us < 0:
            raise ValueError(f"negative t_us {t_us} on topic {topic!r}: MCAP log times are unsigned")
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._channels[topic] = self._open_channel(topic, message)
        payload = channel[1](message)
        channel[0].base.log(payload, t_us * 1000)  # Channel.log minus its JSON/str dispatch
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self._chunk_bytes += len(payload) + _MESSAGE_RECORD_BYTES
        if self._chunk_bytes >= _CHUNK_BYTES or t_us >= self._chunk_due_us:
            self._writer.flush()  # ends the chunk and writes it (and its message indexes) to the file
            self._chunk_bytes = 0
            self._chunk_due_us = t_us + _CHUNK_SPAN_US

    def _open_channel(self, topic: str, message: Any) -> tuple[foxglove.Channel, Callable[[Any], bytes]]:
        """The channel of ``topic`` (its message type's schema registered once) and the payload function of its
        messages: the direct encoder of ``io.cdr_fast`` for the control-rate types, else the ROS 2 mapping and
        the schema-compiled encoder."""
        fast = FAST_ENCODERS.get(type(message))
        datatype = fast[0] if fast is not None else to_ros2(message)[0]  # TypeError for unknown types
        schema = self._schemas.get(datatype)
        if schema is None:
            text = msgdef(datatype)
            schema = (foxglove.Schema(name=datatype, encoding=SchemaEncoding.ROS2, data=text.encode()),
                      compile_encoder(datatype, text))
            self._schemas[datatype] = schema
        encode = schema[1]
        payload = fast[1] if fast is not None else lambda m: encode(to_ros2(m)[1])
        channel = foxglove.Channel(topic, schema=schema[0], message_encoding=MessageEncoding.CDR, context=self._context)
        return channel, payload

    @property
    def schema_count(self) -> int:
        """Number of schemas registered so far (one per datatype)."""
        return len(self._schemas)

    def close(self) -> None:
        """Finish the MCAP stream and close the file; a second call does nothing."""
        if self._closed:
            return
        self._closed = True
        try:
            self._writer.close()
        finally:
            for channel, _ in self._channels.values():
                channel.close()

    def __enter__(self) -> McapLogger:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def read_mcap(path: str | Path, *, allow_truncated: bool = False) -> list[tuple[str, str, int, Any]]:
    """All messages of an MCAP file as ``(topic, datatype, log_time_ns, decoded_message)``, in log-time order.

    Messages are decoded from their ``ros2msg`` schemas with ``mcap_ros2``; fields are attributes. A file that
    does not end with its summary and footer (a killed run) raises ValueError naming it, unless
    ``allow_truncated``: then the messages of its whole records are returned (``read_mcap_prefix`` also says how
    many bytes were cut off).
    """
    if allow_truncated:
        return read_mcap_prefix(path).messages
    with Path(path).open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        try:
            return [
                (channel.topic, schema.name if schema is not None else "", message.log_time, decoded)
                for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True)
            ]
        except McapError as e:
            raise ValueError(f"{path}: not a complete MCAP file ({type(e).__name__}: {e}); a run that was "
                             "killed leaves one, read it with allow_truncated=True") from e


@dataclass(frozen=True)
class McapPrefix:
    """What an MCAP file that may have been cut off holds (``read_mcap_prefix``).

    ``messages`` as ``read_mcap`` gives them, from the header and the whole records that follow it (whole
    chunks only); ``size_bytes`` the file's size, ``whole_bytes`` how many of them those records (and, when
    ``complete``, the footer and closing magic) take; ``complete``: the file ends with its footer and magic.
    """

    messages: list[tuple[str, str, int, Any]]
    size_bytes: int
    whole_bytes: int
    complete: bool

    @property
    def truncated_bytes(self) -> int:
        """Bytes after the last whole record: the part of a record the writer had not finished (0 if none)."""
        return self.size_bytes - self.whole_bytes


def read_mcap_prefix(path: str | Path) -> McapPrefix:
    """The messages of an MCAP file up to its last whole record, also when the writer was killed mid-file.

    The file is walked record by record (opcode and length only) up to the first record that runs past its end;
    those whole records are read by the ``mcap`` library's linear reader (chunk CRCs checked) and decoded with
    ``mcap_ros2``. A file that is not an MCAP prefix at all, or a whole record the library rejects (a corrupt
    chunk, a CRC mismatch), raises ValueError naming the file.
    """
    path = Path(path)
    with path.open("rb") as f:
        size = os.fstat(f.fileno()).st_size
        end, complete = _whole_records_end(f, size, path)
        f.seek(0)
        prefix = io.BytesIO(f.read(end))
    reader = NonSeekingReader(prefix, validate_crcs=True, decoder_factories=[DecoderFactory()])
    messages = []
    try:
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
            messages.append((channel.topic, schema.name if schema is not None else "", message.log_time, decoded))
    except EndOfFile:
        if complete or prefix.tell() != end:  # the library wanted more than the whole records there are
            raise ValueError(f"{path}: MCAP record cut off at byte {prefix.tell()} of {end} whole") from None
    except (McapError, CRCValidationError) as e:
        raise ValueError(f"{path}: corrupt MCAP record before byte {prefix.tell()}: {type(e).__name__}: {e}") from e
    messages.sort(key=lambda m: m[2])  # stable: equal log times keep the file's order, as read_mcap does
    return McapPrefix(messages, size, end, complete)


def _whole_records_end(f: IO[bytes], size: int, path: Path) -> tuple[int, bool]:
    """Where the magic, header and whole records at the start of ``f`` (``size`` bytes) end, and whether they end
    with the footer and closing magic. A placeholder length (a chunk streamed by a seeking writer) runs past the
    end of the file like any cut-off record."""
    magic = f.read(len(_MAGIC))
    if magic != _MAGIC[: len(magic)]:
        raise ValueError(f"{path}: not an MCAP file (its first bytes are {magic!r}, not the MCAP magic)")
    if len(magic) < len(_MAGIC):
        return 0, False
    pos = len(_MAGIC)
    while True:
        head = f.read(_RECORD_HEAD.size)
        if len(head) < _RECORD_HEAD.size:
            return pos, False
        opcode, length = _RECORD_HEAD.unpack(head)
        record_end = pos + _RECORD_HEAD.size + length
        if record_end > size:
            return pos, False
        if opcode == Opcode.FOOTER:
            f.seek(record_end)
            if f.read(len(_MAGIC) + 1) == _MAGIC:
                return record_end + len(_MAGIC), True
            return record_end, False  # the closing magic cut off (or something after it): not complete
        f.seek(record_end)
        pos = record_end
