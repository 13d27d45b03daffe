"""In-memory deterministic bus with virtual time: many nodes in one process, one event order.

Every message still goes through the codec, so node tests exercise the same bytes as Zenoh, and
delivery follows Zenoh's: a sensor subscription keeps only its latest undelivered sample (latest
wins, counted as overwritten), a control subscription gets every message in order. Time only moves
when every queue is empty: it jumps to the next timer. Same inputs, same run.
"""

from __future__ import annotations

import heapq
import itertools
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from schemas import Message, encode
from schemas.keys import Stream, Topic
from sge.bus.base import Bus, Handler, RawHandler, key_matches


@dataclass(eq=False)
class _Subscription:
    pattern: str
    topic: Topic
    handler: Handler
    owner: MemoryBus
    ring: tuple[str, bytes] | None = None  # a sensor sample waiting to be delivered

    def deliver(self, key: str, payload: bytes) -> None:
        if not self.owner.closed:
            msg = self.owner._decode(self.topic, key, payload)
            if msg is not None:
                self.handler(msg)


@dataclass(eq=False)
class _RawSubscription:
    pattern: str
    handler: RawHandler
    owner: MemoryBus

    def deliver(self, key: str, sample: tuple[bytes, bytes | None, int]) -> None:
        if not self.owner.closed:
            self.handler(key, *sample)


class MemoryHub:
    def __init__(self, robot: str = "robot"):
        self.robot = robot
        self.time = 0.0
        self.stopped = False
        # What is waiting: (subscription, key, payload) for control messages, (subscription, None, None)
        # for a sensor subscription whose ring holds a sample.
        self._queue: deque[tuple[_Subscription | _RawSubscription, str | None, object]] = deque()
        self._subs: list[_Subscription] = []
        self._raw_subs: list[_RawSubscription] = []
        self.tokens: dict[str, MemoryBus] = {}  # liveliness tokens at raw keys, by their holder
        self._servers: list[tuple[str, Callable[[], Message], MemoryBus, bool]] = []  # ..., when idle
        self._timers: list[tuple[float, int, float, Callable[[], None], MemoryBus]] = []
        self._seq = itertools.count()
        self._presence: dict[str, MemoryBus] = {}
        self._watchers: list[tuple[Callable[[str, bool], None], MemoryBus]] = []
        self._match_cache: dict[str, list[_Subscription]] = {}

    def bus(self) -> MemoryBus:
        return MemoryBus(self)

    def subscribe(self, sub: _Subscription) -> None:
        self._subs.append(sub)
        self._match_cache.clear()

    def subscribe_raw(self, sub: _RawSubscription) -> None:
        self._raw_subs.append(sub)

    def publish(self, key: str, stream: Stream, payload: bytes, attachment: bytes | None = None) -> None:
        published = time.time_ns()
        for raw in self._raw_subs:
            if key_matches(raw.pattern, key):
                self._queue.append((raw, key, (payload, attachment, published)))
        for sub in self._matching(key):
            if stream is Stream.CONTROL:
                self._queue.append((sub, key, payload))
                continue
            if sub.ring is None:
                self._queue.append((sub, None, None))
            else:
                sub.owner.counters[f"overwritten.{sub.topic.path}"] += 1
            sub.ring = (key, payload)

    def serve(self, key: str, handler: Callable[[], Message], owner: MemoryBus, when_idle: bool) -> None:
        self._servers.append((key, handler, owner, when_idle))

    def servers(self, pattern: str) -> list[tuple[str, Callable[[], Message], MemoryBus, bool]]:
        return [s for s in self._servers if not s[2].closed and key_matches(pattern, s[0])]

    def add_timer(self, period: float, callback: Callable[[], None], owner: MemoryBus) -> None:
        heapq.heappush(self._timers, (self.time + period, next(self._seq), period, callback, owner))

    def watch(self, handler: Callable[[str, bool], None], owner: MemoryBus) -> None:
        self._watchers.append((handler, owner))

    def alive(self) -> set[str]:
        return set(self._presence)

    def set_presence(self, service: str, bus: MemoryBus, alive: bool) -> None:
        if alive:
            self._presence[service] = bus
        else:
            self._presence.pop(service, None)
        for handler, owner in list(self._watchers):
            if not owner.closed:
                handler(service, alive)

    def _matching(self, key: str) -> list[_Subscription]:
        found = self._match_cache.get(key)
        if found is None:
            found = self._match_cache[key] = [s for s in self._subs if key_matches(s.pattern, key)]
        return found

    def drain(self) -> None:
        while self._queue:
            sub, key, payload = self._queue.popleft()
            if key is None:
                (key, payload), sub.ring = sub.ring, None
            sub.deliver(key, payload)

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
        self.hub.publish(self.key(topic, service), topic.stream, encode(msg))

    def subscribe(self, topic: Topic, handler: Handler, service: str | None = None) -> None:
        self._subscribed(topic)
        self.hub.subscribe(_Subscription(self.key(topic, service), topic, handler, self))

    def subscribe_raw(self, pattern: str, handler: RawHandler) -> None:
        self.hub.subscribe_raw(_RawSubscription(pattern, handler, self))

    def publish_raw(self, key: str, payload: bytes, attachment: bytes | None = None,
                    stream: Stream = Stream.CONTROL) -> None:
        self.hub.publish(key, stream, bytes(payload), attachment)

    def declare_token(self, key: str) -> None:
        self.hub.tokens[key] = self

    def session_id(self) -> str:
        return f"{id(self):032x}"

    def serve(self, topic: Topic, handler: Callable[[], Message | None], service: str | None = None,
              when_idle: bool = False) -> None:
        self.hub.serve(self.key(topic, service), handler, self, when_idle)

    def request(self, topic: Topic, timeout: float = 1.0, service: str | None = None) -> list[Message]:
        servers = self.hub.servers(self.key(topic, service))
        if any(when_idle for *_, when_idle in servers):
            self.hub.drain()  # they answer once nothing is waiting for them
        replies = []
        for key, handler, _owner, _ in servers:
            if (answer := handler()) is not None and (msg := self._decode(topic, key, encode(answer))) is not None:
                replies.append(msg)
        return replies

    def declare_alive(self, service: str) -> None:
        self._services.append(service)
        self.hub.set_presence(service, self, True)

    def alive(self, timeout: float = 1.0) -> set[str]:
        return self.hub.alive()

    def on_presence(self, handler: Callable[[str, bool], None]) -> None:
        self.hub.watch(handler, self)

    def timer(self, period: float, callback: Callable[[], None]) -> None:
        if period <= 0:
            raise ValueError(f"timer period must be positive, got {period}")
        self.hub.add_timer(period, callback, self)

    def now(self) -> float:
        return self.hub.time

    def spin(self, should_stop: Callable[[], bool], max_seconds: float | None = None) -> None:
        end = None if max_seconds is None else self.hub.time + max_seconds
        self.hub.run(until=should_stop, max_time=end)

    def close(self) -> None:
        """Like a killed process: subscriptions, timers and presence vanish."""
        self.closed = True
        for service in self._services:
            self.hub.set_presence(service, self, False)
        for key in [k for k, holder in self.hub.tokens.items() if holder is self]:
            del self.hub.tokens[key]
