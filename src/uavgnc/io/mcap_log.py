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
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any

import foxglove
from foxglove.mcap import MCAPWriteOptions
from mcap.reader import make_reader
from mcap.well_known import MessageEncoding, Profile, SchemaEncoding
from mcap_ros2.decoder import DecoderFactory

from uavgnc.io.cdr_encoder import Encoder, compile_encoder
from uavgnc.io.cdr_fast import FAST_ENCODERS
from uavgnc.io.ros2_convert import to_ros2
from uavgnc.io.ros2_msgdefs import msgdef

_CHUNK_BYTES = 1024 * 1024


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
        options = MCAPWriteOptions(profile=Profile.ROS2, chunk_size=_CHUNK_BYTES, compression_threads=0)
        self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self._context,
                                          writer_options=options)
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
        channel[0].base.log(channel[1](message), t_us * 1000)  # Channel.log minus its JSON/str dispatch
        self.counts[topic] = self.counts.get(topic, 0) + 1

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
