"""In-memory deterministic bus with virtual time: many nodes in one process, one event order.

Every message still goes through the codec, so node tests exercise the same bytes as Zenoh.
Time only moves when every queue is empty: it jumps to the next timer. Same inputs, same run.
"""

from __future__ import annotations

import heapq
import itertools
from collections import deque
from collections.abc import Callable

from schemas import Message, encode
from schemas.keys import Topic
from sge.bus.base import Bus, Handler, key_matches


class MemoryHub:
    def __init__(self, robot: str = "robot"):
        self.robot = robot
        self.time = 0.0
        self._queue: deque[tuple[str, bytes]] = deque()
        self._subs: list[tuple[str, Topic, Handler, MemoryBus]] = []
        self._servers: list[tuple[str, Callable[[], Message], MemoryBus]] = []
        self._timers: list[tuple[float, int, float, Callable[[], None], MemoryBus]] = []
        self._seq = itertools.count()
        self._presence: dict[str, MemoryBus] = {}
        self._watchers: list[tuple[Callable[[str, bool], None], MemoryBus]] = []
        self.stopped = False
        self._match_cache: dict[str, list] = {}
        self._match_cache_size = -1

    def bus(self) -> MemoryBus:
        return MemoryBus(self)

    def _set_presence(self, service: str, bus: MemoryBus, alive: bool) -> None:
        if alive:
            self._presence[service] = bus
        else:
            self._presence.pop(service, None)
        for handler, owner in list(self._watchers):
            if not owner.closed:
                handler(service, alive)

    def _matching(self, key: str) -> list:
        """Subscriptions for a key, cached until the subscription list changes."""
        if self._match_cache_size != len(self._subs):
            self._match_cache, self._match_cache_size = {}, len(self._subs)
        found = self._match_cache.get(key)
        if found is None:
            found = self._match_cache[key] = [s for s in self._subs if key_matches(s[0], key)]
        return found

    def drain(self) -> None:
        while self._queue:
            key, payload = self._queue.popleft()
            for _pattern, topic, handler, owner in self._matching(key):
                if not owner.closed:
                    msg = owner._decode(topic, key, payload)
                    if msg is not None:
                        handler(msg)

    def step(self) -> bool:
        """Drain, then advance to and fire the next timer; False when nothing is left to do."""
        self.drain()
        while self._timers:
            due, _, period, callback, owner = heapq.heappop(self._timers)
            if owner.closed:
                continue
            self.time = max(self.time, due)
            heapq.heappush(self._timers, (due + period, next(self._seq), period, callback, owner))
            callback()
            self.drain()
            return True
        return False

    def run(self, until: Callable[[], bool] = lambda: False, max_time: float | None = None) -> None:
        while not until() and not self.stopped:
            if max_time is not None and self._timers and self._timers[0][0] > max_time:
                self.time = max_time
                self.drain()
                return
            if not self.step():
                return


class MemoryBus(Bus):
    """One node's endpoint on a ``MemoryHub``."""

    def __init__(self, hub: MemoryHub):
        super().__init__(hub.robot)
        self.hub = hub
        self.closed = False
        self._services: list[str] = []

    def publish(self, topic: Topic, msg: Message, service: str | None = None) -> None:
        self.counters[f"published.{topic.path}"] += 1
        self.hub._queue.append((self.key(topic, service), encode(msg)))

    def subscribe(self, topic: Topic, handler: Handler, service: str | None = None) -> None:
        self.hub._subs.append((self.key(topic, service), topic, handler, self))

    def serve(self, topic: Topic, handler: Callable[[], Message], service: str | None = None) -> None:
        self.hub._servers.append((self.key(topic, service), handler, self))

    def request(self, topic: Topic, timeout: float = 1.0, service: str | None = None) -> list[Message]:
        pattern = self.key(topic, service)
        replies = []
        for key, handler, owner in self.hub._servers:
            if not owner.closed and key_matches(pattern, key):
                msg = self._decode(topic, key, encode(handler()))
                if msg is not None:
                    replies.append(msg)
        return replies

    def declare_alive(self, service: str) -> None:
        self._services.append(service)
        self.hub._set_presence(service, self, True)

    def alive(self, timeout: float = 1.0) -> set[str]:
        return set(self.hub._presence)

    def on_presence(self, handler: Callable[[str, bool], None]) -> None:
        self.hub._watchers.append((handler, self))

    def timer(self, period: float, callback: Callable[[], None]) -> None:
        if period <= 0:
            raise ValueError(f"timer period must be positive, got {period}")
        heapq.heappush(self.hub._timers, (self.hub.time + period, next(self.hub._seq), period, callback, self))

    def now(self) -> float:
        return self.hub.time

    def spin(self, should_stop: Callable[[], bool], max_seconds: float | None = None) -> None:
        end = None if max_seconds is None else self.hub.time + max_seconds
        self.hub.run(until=should_stop, max_time=end)

    def close(self) -> None:
        """Like a killed process: subscriptions, timers and presence vanish."""
        self.closed = True
        for service in self._services:
            self.hub._set_presence(service, self, False)
