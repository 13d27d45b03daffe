"""Reading an SGE recording back: the messages of its SGE channels, in file order, decoded.

A truncated file (a recorder killed mid-chunk) is read up to its last complete record, a chunk that
does not read is skipped (``sim_bridge.reading``), and a message that does not decode is skipped: one
line each in the report, naming the file, the channel and the byte offset; the rest is read.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Header, Message
from mcap.stream_reader import StreamReader

from schemas import DecodeError, decode
from schemas import Message as SgeMessage
from schemas.keys import Topic, parse_key
from services.recorder.mcap_file import SGE_ENCODING
from sim_bridge.reading import ReadReport as Report
from sim_bridge.reading import mcap_records


@dataclass(frozen=True)
class Recorded:
    log_time_ns: int  # when the recorder received it
    publish_time_ns: int  # when its publisher sent it (the log time in recordings made before it was kept)
    key: str
    topic: Topic
    service: str | None
    msg: SgeMessage


def profile(path: Path) -> str:
    """The MCAP header's profile: "" for SGE's recordings (and what does not say), "ros1"/"ros2" for bags."""
    with open(path, "rb") as f:
        try:
            record = next(iter(StreamReader(f, emit_chunks=True).records))
        except (McapError, ValueError, EOFError, StopIteration):
            return ""
    return record.profile if isinstance(record, Header) else ""


def read_recording(path: Path, report: Report) -> Iterator[Recorded]:
    channels: dict[int, Channel] = {}
    for offset, record in mcap_records(path, report):
        if isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                report.add("no_channel", f"{path}: a message at byte ~{offset} names channel {record.channel_id}, "
                                         "which the file never declared; skipped")
            elif channel.message_encoding == SGE_ENCODING and (found := _decoded(path, channel, record, offset, report)):
                yield found


def _decoded(path: Path, channel: Channel, record: Message, offset: int, report: Report) -> Recorded | None:
    parsed = parse_key(channel.topic)
    if parsed is None:
        report.add("unknown_channel", f"{path}: channel {channel.topic}: not an SGE topic of this version; skipped")
        return None
    _, topic, service = parsed
    try:
        msg = decode(record.data, topic.model)
    except DecodeError as e:
        report.add("undecodable", f"{path}: channel {channel.topic}, message at byte ~{offset}: {e}; skipped")
        return None
    return Recorded(record.log_time, record.publish_time, channel.topic, topic, service, msg)
