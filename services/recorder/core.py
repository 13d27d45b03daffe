"""What the recorder does with one sample: its bytes on the key's own channel, exactly as they crossed
the wire (what ``sge replay`` republishes), and, for the streams a person looks at, Foxglove's views.

A sample that does not decode is still recorded (it is what was sent) and counted; it gets no view.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable

from schemas import DecodeError, Message, decode
from schemas.keys import (
    CAMERA_INFO,
    DEPTH,
    EXPLORED,
    LABELS,
    LABELS_GT,
    LIDAR,
    REGISTERED_SCAN,
    RGB,
    SAMPLER_DEBUG,
    Topic,
    parse_key,
)
from services.recorder.live import LiveServer
from services.recorder.mcap_file import SGE_ENCODING, McapFile
from services.recorder.views import FoxgloveViews

# viewed at most view_rate_hz: the images and clouds (most of the bytes) and the camera's calibration (it never changes)
RATE_LIMITED = frozenset({RGB, DEPTH, LABELS, LABELS_GT, SAMPLER_DEBUG, LIDAR, REGISTERED_SCAN, CAMERA_INFO})
UNKNOWN_ENCODING = "unknown"  # a key no SGE topic owns: its bytes are kept, their format is not known


@functools.cache
def schema_of(topic: Topic) -> tuple[str, str, bytes]:
    """The channel's schema record: the message's name and its JSON Schema (the fields; arrays travel
    as raw bytes after the codec's JSON block)."""
    return topic.model.SCHEMA, "jsonschema", json.dumps(topic.model.model_json_schema()).encode()


@functools.cache
def foxglove_schema(kind: type) -> tuple[str, str, bytes]:
    """A Foxglove message type's schema record: its protobuf FileDescriptorSet."""
    schema = kind.get_schema()
    return schema.name, schema.encoding, bytes(schema.data)


def nanoseconds(stamp: float) -> int:
    return max(int(round(stamp * 1e9)), 0)


class Recorder:
    def __init__(self, file: McapFile | None, live: LiveServer | None, foxglove: bool, view_rate_hz: float,
                 count: Callable[..., None]):
        self.file, self.live = file, live
        self.foxglove_file = foxglove and file is not None
        self.views = FoxgloveViews()
        self.view_period = 1.0 / view_rate_hz if view_rate_hz > 0 else 0.0
        self._last_view: dict[Topic, int] = {}
        self.count = count  # count(counter, message, *args): the node's counted, rate-limited log
        self.recorded = self.recorded_bytes = self.live_messages = 0

    @staticmethod
    def channels() -> dict[str, type]:
        return FoxgloveViews().channels()

    def add(self, key: str, payload: bytes, log_time_ns: int, publish_time_ns: int | None = None) -> None:
        parsed = parse_key(key)
        topic = parsed[1] if parsed else None
        if self.file is not None:
            self._write_raw(key, topic, payload, log_time_ns, publish_time_ns or log_time_ns)
        channels = self.views.channels_of(topic) if topic else ()
        to_live = self.live is not None and bool(channels)  # converted with no client too: latched for one
        if not channels or not (self.foxglove_file or to_live):
            return
        if not self._view_due(topic, log_time_ns):
            return
        msg = self._decode(topic, key, payload)
        if msg is None:
            return
        adds = topic is EXPLORED and not msg.full  # a batch of new voxels, drawn beside the earlier ones
        for channel, view in self.views.convert(topic, msg):
            self._write_view(channel, view, log_time_ns, nanoseconds(msg.stamp), to_live, adds)

    def _view_due(self, topic: Topic, log_time_ns: int) -> bool:
        """Whether a view is due: ``RATE_LIMITED`` topics at most ``view_rate_hz`` of log time (the time a
        viewer plays by), the rest every message."""
        if topic not in RATE_LIMITED or not self.view_period:
            return True
        last = self._last_view.get(topic)
        if last is not None and last <= log_time_ns < last + self.view_period * 1e9:
            return False
        self._last_view[topic] = log_time_ns
        return True

    def _decode(self, topic: Topic, key: str, payload: bytes) -> Message | None:
        try:
            return decode(payload, topic.model)
        except DecodeError as e:
            self.count(f"undecodable.{topic.path}", "recorded a message on %s that does not decode, with no view: %s",
                       key, e)
            return None

    def _write_raw(self, key: str, topic: Topic | None, payload: bytes, log_ns: int, publish_ns: int) -> None:
        """The bytes as sent, with the publisher's time of sending (the order they were sent in: receipt can
        reorder them, Zenoh's priorities let control messages overtake large frames; the stamp is inside)."""
        if topic is None:
            channel = self.file.channel(key, UNKNOWN_ENCODING)
        else:
            channel = self.file.channel(key, SGE_ENCODING, schema_of(topic),
                                        {"sge_version": str(topic.model.VERSION), "stream": topic.stream.value})
        self.file.write(channel, payload, log_ns, publish_ns)
        self.recorded += 1
        self.recorded_bytes += len(payload)

    def _write_view(self, channel: str, view, log_ns: int, stamp_ns: int, to_live: bool, adds: bool) -> None:
        data = view.encode()
        if self.foxglove_file:
            self.file.write(self.file.channel(channel, "protobuf", foxglove_schema(type(view))), data, log_ns, stamp_ns)
        if to_live:
            self.live.log(channel, data, log_ns, adds)
            self.live_messages += 1
