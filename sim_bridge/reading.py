"""Reading recorded files that may be damaged: a report of what was left out, and the records of an MCAP
file in order, up to where it is cut (a recorder killed mid-chunk) and past chunks that do not read.

Shared by ``sge replay`` (SGE's recordings) and the ROS 2 bridge's bag reader (a cut-short ROS 2 bag).
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from sge.bus.base import worth_logging

log = logging.getLogger("sge.reading")
MAX_PROBLEMS = 200  # lines kept in a report; the counts go on
MAGIC = b"\x89MCAP0\r\n"


@dataclass
class ReadReport:
    """What was left out of a file, and why: one line each (the first ``MAX_PROBLEMS``), counts by reason."""

    problems: list[str] = field(default_factory=list)
    counts: Counter = field(default_factory=Counter)
    read: int = 0  # messages converted and yielded

    def add(self, reason: str, line: str) -> None:
        self.counts[reason] += 1
        if len(self.problems) < MAX_PROBLEMS:
            self.problems.append(line)
        if worth_logging(self.counts[reason]):
            log.warning("%s [%s #%d]", line, reason, self.counts[reason])


def is_mcap(path: Path) -> bool:
    with open(path, "rb") as f:
        return f.read(len(MAGIC)) == MAGIC


def mcap_records(path: Path, report: ReadReport) -> Iterator[tuple[int, Schema | Channel | Message]]:
    """(byte offset of its chunk or record, record) for each schema, channel and message, in file order.
    Where the framing breaks (the file ends inside a record) reading stops; a chunk whose checksum
    fails or whose contents do not decompress is skipped: one report line each, with the offset."""
    with open(path, "rb") as f:
        reader, offset = StreamReader(f, emit_chunks=True, validate_crcs=True).records, 0
        while True:
            try:
                record = next(reader)
            except StopIteration:
                return
            except (McapError, ValueError, EOFError) as e:
                report.add("truncated", f"{path}: readable up to byte {offset} of {path.stat().st_size} "
                                        f"({type(e).__name__}: {e or 'the file ends inside a record'}); the rest is not read")
                return
            at, offset = offset, f.tell()
            if not isinstance(record, Chunk):
                if isinstance(record, Schema | Channel | Message):
                    yield at, record
                continue
            try:
                inner = breakup_chunk(record, validate_crc=True)
            except Exception as e:  # noqa: BLE001 - a CRC mismatch, or the decompressor's own error type
                report.add("bad_chunk", f"{path}: chunk at byte ~{at} skipped ({type(e).__name__}: {e})")
                continue
            yield from ((at, r) for r in inner if isinstance(r, Schema | Channel | Message))
