from __future__ import annotations

import time

from services.recorder.config import RecorderConfig
from services.recorder.core import Recorder
from services.recorder.live import LiveServer
from services.recorder.mcap_file import McapFile, recording_path
from sge.allocator import keep_freed_memory
from sge.bus import Bus
from sge.node import Node

MB = 1e6
RESEND_PERIOD_S = 0.2  # how soon a client that subscribes late gets what its channels last carried
# Every sample is copied out of Zenoh and every chunk built, compressed and written in fresh buffers of
# megabytes: kept on the heap (glibc's largest threshold) they are reused, not faulted in anew each time.
HEAP_BELOW, TRIM_ABOVE = 32 << 20, 64 << 20


class RecorderNode(Node):
    name = "recorder"

    def __init__(self, bus: Bus, config: RecorderConfig):
        super().__init__(bus, config)
        if config.output is None and config.live_port is None:
            raise ValueError("nothing to do: give an output file (output) or a live_port to serve on")
        if not keep_freed_memory(HEAP_BELOW, TRIM_ABOVE):
            self.log.info("the C library's allocator cannot be tuned here: large buffers are mapped anew each time")
        self.file = McapFile(recording_path(config.output), config.compression, config.chunk_bytes) if config.output else None
        self.live = None
        if config.live_port is not None:
            try:
                self.live = LiveServer(config.live_host, config.live_port, f"sge {config.robot}",
                                       Recorder.channels())
            except RuntimeError as e:  # the port is taken, or the host is not this machine's
                raise OSError(f"cannot serve the live view on {config.live_host}:{config.live_port}: {e}") from e
            bus.timer(RESEND_PERIOD_S, self.live.resend)
            self.log.info("live view on ws://%s:%d (Foxglove: open connection, Foxglove WebSocket)",
                          config.live_host, self.live.port)
        self.recorder = Recorder(self.file, self.live, config.foxglove, config.view_rate_hz, self.count)
        self._cpu, self._wall = time.process_time(), time.monotonic()
        bus.subscribe_raw(f"sge/{config.robot}/{config.keys}", self.on_sample)
        if self.file is not None:
            bus.timer(config.flush_period_s, self.file.flush)
            self.log.info("recording sge/%s/%s into %s", config.robot, config.keys, self.file.path)

    def on_sample(self, key: str, payload: bytes, _attachment: bytes | None, published_ns: int | None) -> None:
        with self.timings.stage("record"):
            self.recorder.add(key, payload, time.time_ns(), published_ns)
        self.counters["received.samples"] += 1

    def publish_diagnostics(self) -> None:
        self.counters["recorded.messages"] = self.recorder.recorded
        self.counters["recorded.bytes"] = self.recorder.recorded_bytes
        self.counters["live.messages"] = self.recorder.live_messages
        super().publish_diagnostics()

    def close(self) -> None:
        wall = max(time.monotonic() - self._wall, 1e-9)
        cpu = 100 * (time.process_time() - self._cpu) / wall
        if self.file is not None:
            self.file.close()
            size = self.file.path.stat().st_size
            self.log.info("recorded %d messages (%.1f MB on the wire) into %s: %.1f MB, %.1f MB per minute; "
                          "CPU %.1f %% of one core", self.recorder.recorded, self.recorder.recorded_bytes / MB,
                          self.file.path, size / MB, size / MB * 60 / wall, cpu)
        if self.live is not None:
            self.live.close()
            self.log.info("served %d live messages; CPU %.1f %% of one core", self.recorder.live_messages, cpu)


class VizNode(RecorderNode):
    name = "viz"
