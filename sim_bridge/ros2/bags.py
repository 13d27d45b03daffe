"""ROS 1 and ROS 2 bags -> SGE messages, through rosbags' AnyReader and the bridge's topic table, so that
``sge replay`` can republish what a robot recorded. Pure: no bus; the bag is only read.

    from sim_bridge.ros2.bags import read_bag
    from sim_bridge.reading import ReadReport, is_mcap, mcap_records
    report = ReadReport()
    for time_ns, topic, msg in read_bag("run.bag", Ros2Config.load(path).inputs, report):
        bus.publish(topic, msg)          # time_ns: when the robot's recorder got it
    print(report.problems)               # one line per message or topic that was left out
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path

from mcap.records import Channel, Schema
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from schemas import Message
from schemas.keys import Topic
from sim_bridge.reading import ReadReport, is_mcap, mcap_records
from sim_bridge.ros2.config import InputSettings, TopicMap
from sim_bridge.ros2.core import Inputs
from sim_bridge.ros2.errors import ConversionError


class BagError(Exception):
    """A bag that cannot be read (missing, truncated, corrupt): the message names the file."""


def _open(path: Path) -> AnyReader:
    if not path.exists():
        raise BagError(f"{path}: no such bag")
    try:  # the default typestore serves ROS 2 bags of old distros, which store no message definitions
        reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY))
        reader.open()
    except Exception as e:  # rosbags wraps sqlite, mcap and rosbag1 errors in its own, not always
        raise BagError(f"{path}: cannot be read as a ROS 1 or ROS 2 bag (truncated or corrupt?): {e}") from None
    return reader


def _wanted(reader: AnyReader, path: Path, inputs: InputSettings, report: ReadReport) -> dict[int, TopicMap]:
    """Connections (by id) the table maps, each checked once; the others are reported and skipped."""
    table = {t.ros: t for t in inputs.enabled()}
    wanted = {}
    for conn in reader.connections:
        row = table.get(conn.topic)
        if row is None:
            report.add("no_mapping", f"{path}: topic {conn.topic} ({conn.msgtype}, {conn.msgcount} messages) "
                                     "has no row in the topic table: skipped")
        elif conn.msgtype != row.type:
            report.add("wrong_type", f"{path}: topic {conn.topic} is {conn.msgtype}, the table says {row.type}: skipped")
        elif conn.msgtype not in reader.typestore.types:
            report.add("unknown_type", f"{path}: topic {conn.topic}: type {conn.msgtype} has no definition: skipped")
        else:
            wanted[id(conn)] = row
    return wanted


def read_bag(path: str | Path, inputs: InputSettings | None = None,
             report: ReadReport | None = None) -> Iterator[tuple[int, Topic, Message]]:
    """``(receive time in ns, SGE topic, message)`` for every message of a mapped topic, in time order.

    ``path``: a ROS 1 ``.bag`` file or a ROS 2 bag folder (sqlite3 or MCAP). ``inputs``: the topic table
    and camera settings (``Ros2Config().inputs`` by default: the CMU stack's topics). A message that does
    not parse or convert, a topic with no row or another type, is left out with a line in ``report``
    naming the file, topic and time; a bag that cannot be read at all raises ``BagError``.
    """
    path = Path(path)
    inputs = inputs or InputSettings()
    report = report if report is not None else ReadReport()
    try:
        reader = _open(path)
    except BagError as e:
        if (cut := _mcap_file(path)) is None:
            raise
        report.add("salvaged", f"{e}; reading the records of {cut.name} as far as they go instead")
        yield from _salvage(cut, inputs, report)
        return
    try:
        wanted = _wanted(reader, path, inputs, report)
        conns = [c for c in reader.connections if id(c) in wanted]
        converter = Inputs(inputs)
        messages = reader.messages(connections=conns) if conns else iter(())
        for conn, time_ns, raw in _guarded(messages, path, report):
            found = _converted(converter, wanted[id(conn)], raw, reader.deserialize, time_ns, path, report)
            if found is not None:
                yield time_ns, *found
    finally:
        reader.close()


def _converted(converter: Inputs, row: TopicMap, raw: bytes, deserialize: Callable[[bytes, str], object],
               time_ns: int, path: Path, report: ReadReport) -> tuple[Topic, Message] | None:
    """The SGE topic and message of one bag message (``deserialize``: ROS 1 or CDR), or None with a line
    in the report."""
    try:
        found = converter.convert(row, deserialize(raw, row.type), report.read)
    except ConversionError as e:
        report.add(f"dropped.{e.reason}", f"{path}: {row.ros} at {time_ns} ns: {e}")
        return None
    except Exception as e:  # rosbags' deserialiser on bytes that do not parse
        report.add("dropped.cdr", f"{path}: {row.ros} at {time_ns} ns: {len(raw)} bytes that do not "
                                  f"parse as {row.type}: {e}")
        return None
    report.read += 1
    return found


def _mcap_file(path: Path) -> Path | None:
    """The MCAP file of a ROS 2 bag (a file, or a folder's only one), when it is one."""
    files = [path] if path.is_file() else sorted(path.glob("*.mcap")) if path.is_dir() else []
    return files[0] if len(files) == 1 and is_mcap(files[0]) else None


def _salvage(path: Path, inputs: InputSettings, report: ReadReport) -> Iterator[tuple[int, Topic, Message]]:
    """A ROS 2 MCAP bag rosbags will not open, read record by record up to where it is cut; its types
    from the Jazzy typestore (every type the topic table takes is a standard one)."""
    typestore, converter = get_typestore(Stores.ROS2_JAZZY), Inputs(inputs)
    table = {t.ros: t for t in inputs.enabled()}
    schemas: dict[int, str] = {}
    rows: dict[int, TopicMap] = {}
    for _, record in mcap_records(path, report):
        if isinstance(record, Schema):
            schemas[record.id] = record.name
        elif isinstance(record, Channel):
            row, kind = table.get(record.topic), schemas.get(record.schema_id, "?")
            if row is None:
                report.add("no_mapping", f"{path}: topic {record.topic} ({kind}) has no row in the topic table: skipped")
            elif kind != row.type:
                report.add("wrong_type", f"{path}: topic {record.topic} is {kind}, the table says {row.type}: skipped")
            else:
                rows[record.id] = row
        elif record.channel_id in rows:
            found = _converted(converter, rows[record.channel_id], record.data, typestore.deserialize_cdr,
                               record.log_time, path, report)
            if found is not None:
                yield record.log_time, *found


def _guarded(messages: Iterator, path: Path, report: ReadReport) -> Iterator:
    """The reader's messages until one cannot be read: then a BagError naming the last good time."""
    last = None
    while True:
        try:
            item = next(messages)
        except StopIteration:
            return
        except Exception as e:
            after = f"after the message at {last} ns" if last is not None else "before any message"
            raise BagError(f"{path}: unreadable {after} ({report.read} read): {e}") from None
        last = item[1]
        yield item
