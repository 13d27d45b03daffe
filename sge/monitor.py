"""Progress monitor: one log line per service appearing or vanishing, mission progress and simulator metrics.

``python -m sge.monitor --config deploy/config/monitor.yaml``; the compose ``viz`` profile runs it until a
visual bridge exists. It only reads the bus, so it can join or leave a running mission at any time.
"""

from __future__ import annotations

import sys

from schemas import Diagnostics, MissionProgress, SimMetrics
from schemas.keys import DIAGNOSTICS, METRICS, PROGRESS
from sge.bus import Bus
from sge.node import Node
from sge.settings import ServiceSettings, service_config


class MonitorConfig(ServiceSettings):
    model_config = service_config("monitor")

    report_period_s: float = 5.0  # bus time between summary lines


class MonitorNode(Node):
    name = "monitor"

    def __init__(self, bus: Bus, config: MonitorConfig):
        super().__init__(bus, config)
        self.progress: MissionProgress | None = None
        self.metrics: SimMetrics | None = None
        self.drops: dict[str, int] = {}
        bus.subscribe(PROGRESS, self.on_progress)
        bus.subscribe(METRICS, self.on_metrics)
        bus.subscribe(DIAGNOSTICS, self.on_diagnostics)
        bus.on_presence(self.on_presence)
        bus.timer(config.report_period_s, self.report)

    def on_presence(self, service: str, alive: bool) -> None:
        self.log.info("%s %s", service, "up" if alive else "gone")

    def on_progress(self, msg: MissionProgress) -> None:
        if self.progress is None or (msg.state, msg.complete) != (self.progress.state, self.progress.complete):
            self.log.info("mission %s%s %s", msg.state, " (complete)" if msg.complete else "", msg.reason)
        self.progress = msg

    def on_metrics(self, msg: SimMetrics) -> None:
        self.metrics = msg

    def on_diagnostics(self, msg: Diagnostics) -> None:
        dropped = sum(v for k, v in msg.counters.items() if k.startswith("dropped"))
        if dropped > self.drops.get(msg.service, 0):
            self.log.warning("%s has dropped %d message(s) so far", msg.service, dropped)
        self.drops[msg.service] = dropped

    def report(self) -> None:
        if self.progress is not None:
            p = self.progress
            self.log.info(
                "progress: %d waypoints, %d visited, %d failed, %d taboo, %d relocations",
                p.waypoints, p.visited, p.failed, p.taboo_regions, p.relocations,
            )
        if self.metrics is not None:
            m = self.metrics
            self.log.info(
                "metrics (%s, t=%.0f s): explored %.1f m3 (%.1f %%), distance %.1f m",
                m.world, m.time, m.explored_volume, m.coverage, m.distance,
            )


if __name__ == "__main__":
    from sge.runtime import main

    sys.exit(main("monitor", MonitorConfig, MonitorNode))
