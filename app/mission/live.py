"""A live progress line for a person watching a mission (rich, or plain lines when not a terminal)."""

from __future__ import annotations

import sys
import time
from collections import deque

from rich.console import Console
from rich.live import Live
from rich.table import Table

from app.mission.monitor import MissionRecord


class AchievedRate:
    """Sim seconds per wall second over the last ``window_s`` of wall time."""

    def __init__(self, window_s: float = 10.0, clock=time.monotonic):
        self.window_s, self.clock = window_s, clock
        self.samples: deque[tuple[float, float]] = deque()

    def update(self, sim_time: float) -> float:
        now = self.clock()
        self.samples.append((now, sim_time))
        while len(self.samples) > 2 and now - self.samples[1][0] >= self.window_s:
            self.samples.popleft()
        (t0, s0), (t1, s1) = self.samples[0], self.samples[-1]
        return (s1 - s0) / (t1 - t0) if t1 > t0 else 0.0


def progress_table(record: MissionRecord, title: str, rate: float) -> Table:
    m, p = record.metrics, record.progress
    table = Table(title=title, show_header=True, header_style="bold")
    columns = ("sim time", "rtf", "explored", "coverage", "distance", "waypoints", "taboo", "visited/failed", "state")
    for column in columns:
        table.add_column(column, justify="right")
    table.add_row(
        f"{record.sim_time:.0f} s",
        f"{rate:.1f}×",
        f"{m.explored_volume:.0f} m³",
        f"{m.coverage:.1f} %",
        f"{m.distance:.0f} m",
        str(p.waypoints),
        str(p.taboo_regions),
        f"{p.visited}/{p.failed}",
        p.state,
    )
    return table


class ProgressView:
    """Redraws in place on a terminal; prints one line every ``every`` seconds of sim time otherwise."""

    def __init__(self, title: str, every: float = 30.0):
        self.title, self.every = title, every
        self.console = Console(stderr=True)
        self.live = Live(console=self.console, refresh_per_second=2) if sys.stderr.isatty() else None
        self._next = 0.0
        self.rate = AchievedRate()

    def __enter__(self) -> ProgressView:
        if self.live is not None:
            self.live.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self.live is not None:
            self.live.__exit__(*exc)

    def update(self, record: MissionRecord) -> None:
        rate = self.rate.update(record.sim_time)
        if self.live is not None:
            self.live.update(progress_table(record, self.title, rate))
        elif record.sim_time >= self._next:
            self._next = record.sim_time + self.every
            m, p = record.metrics, record.progress
            print(f"[mission] t={record.sim_time:.0f}s rtf={rate:.1f} explored={m.explored_volume:.0f}m³ coverage={m.coverage:.1f}% "
                  f"distance={m.distance:.0f}m waypoints={p.waypoints} taboo={p.taboo_regions} state={p.state}",
                  file=sys.stderr, flush=True)
