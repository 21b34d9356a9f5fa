"""MCAP log of bus messages with ROS 2 (``ros2msg``/CDR) schemas, readable by Foxglove and ``ros2 bag``.

Usage::

    with McapLogger(run.log_mcap) as logger:
        bus.add_recorder(logger.record)
        ...  # run

Each datatype's schema is registered once; each topic gets one channel; every message is written with
``log_time = publish_time = t_us · 1000`` ns (simulation time since the start of the run). Payloads are
serialised by the per-type encoders that ``io.cdr_encoder`` compiles from the schemas (the same bytes as
``mcap_ros2``'s dynamic encoder, ≈ 20× faster); the file is written by ``mcap``'s writer with the ``ros2``
profile, zstd-compressed chunks of 1 MiB and CRCs, as ``mcap_ros2.writer.Writer`` writes it.
"""

from __future__ import annotations

from pathlib import Path
from types import TracebackType
from typing import IO, Any

from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory

from uavgnc.io.cdr_encoder import Encoder, compile_encoder
from uavgnc.io.ros2_convert import to_ros2
from uavgnc.io.ros2_msgdefs import msgdef


class McapLogger:
    """Writes bus messages to an MCAP file; ``record(topic, message)`` is a ``TopicBus`` recorder.

    ``path`` is the output file (its parent folder must exist). ``close()`` (or leaving the ``with`` block)
    writes the summary; recording after that raises RuntimeError. ``counts`` gives messages per topic.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file: IO[bytes] = self.path.open("wb")
        try:
            self._writer = Writer(self._file, chunk_size=1024 * 1024, compression=CompressionType.ZSTD,
                                  enable_crcs=True)
            self._writer.start(profile=Profile.ROS2, library="uavgnc")
        except BaseException:
            self._file.close()
            raise
        self._schemas: dict[str, tuple[int, Encoder]] = {}  # datatype → (schema id, its compiled encoder)
        self._channels: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self._closed = False

    def record(self, topic: str, message: Any) -> None:
        """Convert ``message`` (TypeError if its type has no ROS 2 conversion) and write it on ``topic``."""
        if self._closed:
            raise RuntimeError(f"McapLogger({self.path}) is closed")
        t_us = int(message.t_us)
        if t_us < 0:
            raise ValueError(f"negative t_us {t_us} on topic {topic!r}: MCAP log times are unsigned")
        datatype, data = to_ros2(message)
        schema = self._schemas.get(datatype)
        if schema is None:
            text = msgdef(datatype)
            schema = (self._writer.register_schema(datatype, SchemaEncoding.ROS2, text.encode()),
                      compile_encoder(datatype, text))
            self._schemas[datatype] = schema
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._writer.register_channel(topic, MessageEncoding.CDR, schema[0])
            self._channels[topic] = channel
        t_ns = t_us * 1000
        self._writer.add_message(channel, log_time=t_ns, data=schema[1](data), publish_time=t_ns)
        self.counts[topic] = self.counts.get(topic, 0) + 1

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
            self._writer.finish()
        finally:
            self._file.close()

    def __enter__(self) -> McapLogger:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def read_mcap(path: str | Path) -> list[tuple[str, str, int, Any]]:
    """All messages of an MCAP file as ``(topic, datatype, log_time_ns, decoded_message)``, in log-time order.

    Messages are decoded from their ``ros2msg`` schemas with ``mcap_ros2``; fields are attributes.
    """
    with Path(path).open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [
            (channel.topic, schema.name if schema is not None else "", message.log_time, decoded)
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True)
        ]
