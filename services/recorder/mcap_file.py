"""An MCAP file written as a mission goes: chunked and compressed, and closed off chunk by chunk, so that a
recorder killed with ``kill -9`` leaves a file readable up to its last complete chunk."""

from __future__ import annotations

import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

SGE_ENCODING = "sge"  # schemas/codec.py's wire format: a JSON block, then raw arrays
PROFILE = ""  # no MCAP profile: the channels are SGE's own and Foxglove's protobuf ones


class RecordingExists(FileExistsError):
    pass


def recording_path(output: Path) -> Path:
    """A file as given; a folder (no suffix) gets one file per start, named by its UTC time."""
    if output.suffix:
        return output
    return output / time.strftime("recording-%Y%m%dT%H%M%SZ.mcap", time.gmtime())


class McapFile:
    def __init__(self, path: Path, compression: str = "lz4", chunk_bytes: int = 4 << 20):
        self.path = path
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(path, "xb")  # never over a recording that exists
        except FileExistsError as e:
            raise RecordingExists(f"{path} exists: give another file, or move it away first") from e
        self._writer = Writer(self._file, chunk_size=chunk_bytes, compression=CompressionType[compression.upper()])
        self._writer.start(profile=PROFILE, library="sge")
        self._file.flush()
        self._schemas: dict[tuple[str, str], int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}

    def channel(self, topic: str, encoding: str, schema: tuple[str, str, bytes] | None = None,
                metadata: dict[str, str] | None = None) -> int:
        """The channel's id, registered (with its schema: name, encoding, data) on first use."""
        found = self._channels.get(topic)
        if found is not None:
            return found
        schema_id = 0  # MCAP's "no schema"
        if schema is not None:
            name, schema_encoding, data = schema
            schema_id = self._schemas.get((name, schema_encoding)) or self._writer.register_schema(
                name=name, encoding=schema_encoding, data=data)
            self._schemas[(name, schema_encoding)] = schema_id
        found = self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding=encoding, schema_id=schema_id, metadata=metadata or {})
        return found

    def write(self, channel_id: int, data: bytes, log_time_ns: int, publish_time_ns: int) -> None:
        sequence = self._sequence[channel_id] = self._sequence.get(channel_id, 0) + 1
        self._writer.add_message(channel_id=channel_id, log_time=log_time_ns, data=data,
                                 publish_time=publish_time_ns, sequence=sequence)

    def flush(self) -> None:
        """Close the chunk in progress and hand it to the OS (it then survives the process)."""
        self._writer.flush()

    def close(self) -> None:
        """Write the summary (indexes, statistics) and close the file."""
        self._writer.finish()
        self._file.close()
