"""Reading an SGE recording back: the messages of its SGE channels, in file order, decoded.

A truncated file (a recorder killed mid-chunk) is read up to its last complete record, a chunk that
does not read is skipped (``sim_bridge.reading``), and a message that does not decode is skipped: one
line each in the report, naming the file, the channel and the byte offset; the rest is read. A periodic
stream that falls silent (a gap: the recorder or the stream was down) is one line too, and is replayed
with its timing.
"""

from __future__ import annotations

import statistics
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Header, Message
from mcap.stream_reader import StreamReader

from schemas import DecodeError, decode
from schemas import Message as SgeMessage
from schemas.keys import Stream, Topic, parse_key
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


# A sensor stream (cameras, LiDAR, poses, the clock: periodic) silent for this many of its usual intervals,
# and at least this long, has a gap
GAP_INTERVALS, MIN_GAP_S = 10, 1.0
RATE_WINDOW = 20  # the usual interval: the median of the last this many
RATE_KNOWN = 5  # intervals seen before a silence can be called a gap


@dataclass
class Gaps:
    """Finds the gaps in the periodic streams of a recording or a bag, by their receive times."""

    path: Path
    report: Report
    first_ns: int | None = None
    _last: dict[str, int] = field(default_factory=dict)
    _intervals: dict[str, deque] = field(default_factory=dict)

    def see(self, key: str, topic: Topic, time_ns: int, offset: int | None = None) -> None:
        self.first_ns = time_ns if self.first_ns is None else self.first_ns
        if topic.stream is not Stream.SENSOR:
            return  # goals, plans, taboo lists: event-driven, no silence is a gap
        last, self._last[key] = self._last.get(key), time_ns
        if last is None or time_ns < last:
            return
        interval, seen = (time_ns - last) * 1e-9, self._intervals.setdefault(key, deque(maxlen=RATE_WINDOW))
        usual = statistics.median(seen) if len(seen) >= RATE_KNOWN else None
        if usual is not None and interval > max(GAP_INTERVALS * usual, MIN_GAP_S):
            where = f", byte ~{offset}" if offset is not None else ""
            self.report.add("gap", f"{self.path}: channel {key}: nothing for {interval:.1f} s (it came every "
                                   f"{usual:.2f} s) from {(last - self.first_ns) * 1e-9:.1f} s into the "
                                   f"recording{where}; replayed with its timing")
            return  # a gap is not one of the stream's intervals
        seen.append(interval)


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
    gaps = Gaps(path, report)
    for offset, record in mcap_records(path, report):
        if isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                report.add("no_channel", f"{path}: a message at byte ~{offset} names channel {record.channel_id}, "
                                         "which the file never declared; skipped")
            elif channel.message_encoding == SGE_ENCODING and (found := _decoded(path, channel, record, offset, report)):
                gaps.see(found.key, found.topic, found.log_time_ns, offset)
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
