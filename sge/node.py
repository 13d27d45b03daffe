"""What every node has: its bus, its config, counters and per-stage timings for diagnostics."""

from __future__ import annotations

import logging
import time
from collections import Counter, deque
from collections.abc import Iterator
from contextlib import contextmanager
from typing import ClassVar

import numpy as np

from schemas import Diagnostics, Header, Sequenced, StageTiming, SyncReply
from schemas.keys import CLOCK, CONFIG, DELIVER, DIAGNOSTICS, SYNC
from sge.bus import Bus
from sge.bus.base import worth_logging
from sge.settings import ServiceSettings

DECODE_DROPS = "dropped.decode."


class StageTimes:
    """Wall-clock cost of named stages (measurement only, never an input to a decision)."""

    def __init__(self, window: int = 500):
        self.window = window
        self._samples: dict[str, deque[float]] = {}
        self._counts: dict[str, int] = {}

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.record(name, (time.perf_counter() - start) * 1e3)

    def record(self, name: str, ms: float) -> None:
        self._samples.setdefault(name, deque(maxlen=self.window)).append(ms)
        self._counts[name] = self._counts.get(name, 0) + 1

    def summary(self) -> dict[str, StageTiming]:
        out = {}
        for name, samples in self._samples.items():
            p50, p95 = np.percentile(np.fromiter(samples, float), [50, 95])
            out[name] = StageTiming(count=self._counts[name], last_ms=samples[-1], p50_ms=p50, p95_ms=p95)
        return out


class Node:
    """Base of every service's node; subclasses subscribe in ``__init__`` and never touch the transport."""

    name: ClassVar[str] = ""

    def __init__(self, bus: Bus, config: ServiceSettings):
        self.bus = bus
        self.config = config
        self.counters = bus.counters
        self.timings = StageTimes()
        self._started = bus.now()
        if config.sequenced:
            bus.hold(exempt=frozenset({CONFIG.path}))
            bus.serve_call(DELIVER, self._deliver, service=self.name)
        bus.subscribe(CONFIG, self._on_config, service=self.name)
        self._clock = -1.0
        self._answered: tuple[float, dict[int, Sequenced]] = (-1.0, {})  # a step's numbered calls: see _deliver
        bus.subscribe(CLOCK, self._on_clock)
        bus.serve(SYNC, self._sync_reply, service=self.name, when_idle=True)

    def _on_clock(self, msg) -> None:
        self._clock = max(self._clock, msg.stamp)

    def _sync_reply(self) -> SyncReply:
        """For a lock-stepped simulator: what this node has taken in and sent, per topic, once it has
        nothing left to do."""
        taken: Counter[str] = Counter()
        sent: dict[str, int] = {}
        for key, n in self.counters.items():
            kind, _, path = key.partition(".")
            if kind in ("received", "overwritten") or key.startswith(DECODE_DROPS):
                taken[path.removeprefix("decode.")] += n
            elif kind == "published":
                sent[path] = n
        return SyncReply(header=Header(stamp=self.bus.now()), service=self.name, taken=dict(taken), sent=sent,
                         clock=self._clock)

    def _deliver(self, request: Sequenced) -> Sequenced:
        """A sequencing simulator's request: handle what it names, answer with what that published.
        A numbered call of the step answered last is answered the same again, and nothing is handled twice."""
        self.bus.published_since()  # what timers sent in between is not part of the sequence
        step, answered = self._answered
        if request.call and request.header.stamp == step and request.call in answered:
            self.counters["deliver.asked_again"] += 1
            return answered[request.call]
        groups = request.split()
        if groups is None:
            self.count("dropped.bad_groups", "delivery groups %s do not split its %d items: handled as one",
                       request.groups[:8], len(request.items))
            groups = [request.items]
        with self.timings.stage("deliver"):
            published = [self._handle_group(items, request.wait_s) for items in groups]
        reply = Sequenced.grouped(published, header=Header(stamp=self._clock))
        if request.call:
            if request.header.stamp != step:
                answered = {}
                self._answered = (request.header.stamp, answered)
            answered[request.call] = reply
        return reply

    def _handle_group(self, items: list[tuple[str, int]], wait_s: float) -> list[tuple[str, int]]:
        self.bus.handle_held(items, wait_s)
        return self.bus.published_since()

    def _on_config(self, msg) -> None:
        try:
            new = self.config.updated(msg.values)
        except ValueError as e:
            self.counters["config_rejected"] += 1
            self.log.warning("rejected configuration update %s: %s", msg.values, e)
            return
        self.counters["config_applied"] += 1
        self.log.info("configuration updated: %s", msg.values)
        self.config = new
        self.reconfigure(new)

    def reconfigure(self, config: ServiceSettings) -> None:
        """Apply a new configuration; nodes whose state depends on config override this."""

    def close(self) -> None:
        """Called once when the service stops (flush results, release files); the bus is still open."""

    @property
    def log(self) -> logging.Logger:
        return logging.getLogger(f"sge.{self.name}")

    def count(self, counter: str, message: str, *args, level: int = logging.WARNING) -> None:
        """Count a repeated event and log its 1st, 10th, 100th... occurrence, so a 30 Hz stream cannot flood."""
        self.counters[counter] += 1
        n = self.counters[counter]
        if worth_logging(n):
            self.log.log(level, f"{message} [{counter} #{n}]", *args)

    def publish_diagnostics(self) -> None:
        msg = Diagnostics(
            header=Header(stamp=self.bus.now()),
            service=self.name,
            uptime_s=self.bus.now() - self._started,
            counters=dict(self.counters),
            timings=self.timings.summary(),
        )
        self.bus.publish(DIAGNOSTICS, msg, service=self.name)
