"""The bus interface every node is written against; a node never knows which transport it has."""

from __future__ import annotations

import functools
import logging
from abc import ABC, abstractmethod
from collections import Counter
from collections.abc import Callable

from schemas import DecodeError, Message, decode
from schemas.keys import Stream, Topic

Handler = Callable[[Message], None]
# key, payload, attachment, and when it was published (ns since the UNIX epoch, by the publisher's clock; None: unknown)
RawHandler = Callable[[str, bytes, bytes | None, int | None], None]
log = logging.getLogger("sge.bus")


def worth_logging(n: int) -> bool:
    """The 1st, 10th, 100th... time a repeated event happens: logged, so that a stream of them cannot flood."""
    return str(n).rstrip("0") == "1"


@functools.lru_cache(maxsize=4096)
def key_matches(pattern: str, key: str) -> bool:
    """Zenoh-style matching: ``*`` is one chunk, ``**`` any number of chunks."""
    p, k = pattern.split("/"), key.split("/")

    def match(i: int, j: int) -> bool:
        if i == len(p):
            return j == len(k)
        if p[i] == "**":
            return any(match(i + 1, jj) for jj in range(j, len(k) + 1))
        return j < len(k) and (p[i] == "*" or p[i] == k[j]) and match(i + 1, j + 1)

    return match(0, 0)


class Bus(ABC):
    """Publish, subscribe, request/reply and presence, with handlers run on the owner's thread."""

    def __init__(self, robot: str):
        self.robot = robot
        self.counters: Counter[str] = Counter()

    def key(self, topic: Topic, service: str | None = None) -> str:
        return topic.key(self.robot, service)

    def _decode(self, topic: Topic, key: str, payload: bytes) -> Message | None:
        """Decode or drop: a bad message is counted and logged (the 1st, 10th, 100th...), never raised
        into the service."""
        try:
            msg = decode(payload, topic.model)
        except DecodeError as e:
            counter = f"dropped.decode.{topic.path}"
            self.counters[counter] += 1
            if worth_logging(self.counters[counter]):
                log.warning("dropped message on %s: %s [%s #%d]", key, e, counter, self.counters[counter])
            return None
        self.counters[f"received.{topic.path}"] += 1
        return msg

    @abstractmethod
    def publish(self, topic: Topic, msg: Message, service: str | None = None) -> None: ...

    @abstractmethod
    def subscribe(self, topic: Topic, handler: Handler, service: str | None = None) -> None:
        """Subscribe; ``service=None`` on a per-service topic subscribes to every service."""

    def _subscribed(self, topic: Topic) -> None:
        """Count the topic as taken from the start (zero so far): a lock-stepped simulator then knows
        to wait for its first message too."""
        self.counters[f"received.{topic.path}"] += 0

    # Raw keys: any key expression, bytes in and out, for what is not an SGE topic (a ROS 2 robot's
    # keys) or must see every message as sent (the recorder).

    @abstractmethod
    def subscribe_raw(self, pattern: str, handler: RawHandler) -> None:
        """Every sample on a key matching ``pattern``, SGE topics included, in arrival order (never a ring)."""

    @abstractmethod
    def publish_raw(self, key: str, payload: bytes, attachment: bytes | None = None,
                    stream: Stream = Stream.CONTROL) -> None: ...

    @abstractmethod
    def declare_token(self, key: str) -> None:
        """Hold a liveliness token at any key while this bus is open."""

    @abstractmethod
    def session_id(self) -> str:
        """This endpoint's id as its peers see it (Zenoh's zid, in hex)."""

    @abstractmethod
    def serve(self, topic: Topic, handler: Callable[[], Message | None], service: str | None = None,
              when_idle: bool = False) -> None:
        """Answer queries on the topic's key with the handler's current message (state for late joiners),
        nothing while it returns None; ``when_idle``: only once every message that arrived before the
        query has been handled."""

    @abstractmethod
    def request(self, topic: Topic, timeout: float = 1.0, service: str | None = None) -> list[Message]: ...

    def request_each(self, topic: Topic, services: list[str], timeout: float = 1.0) -> list[Message]:
        """``request`` of a per-service topic from each of these services (at once, where the transport can)."""
        return [msg for service in services for msg in self.request(topic, timeout, service)]

    # Sequenced delivery, for a simulator that decides the order in which every service handles every
    # message (the in-memory bus's order, over a transport); only a transport between processes has it.

    def hold(self, exempt: frozenset[str] = frozenset()) -> None:
        """From now on keep every arriving message (but on the ``exempt`` topic paths) until ``handle_held``."""
        raise NotImplementedError(f"{type(self).__name__} delivers in one order already")

    def handle_held(self, items: list[tuple[str, int]], wait_s: float) -> None:
        """Handle these held messages (topic path, publisher's sequence number) in order, waiting up to
        ``wait_s`` for one still on its way; older ones on the same path are dropped (overwritten)."""
        raise NotImplementedError(f"{type(self).__name__} delivers in one order already")

    def published_since(self) -> list[tuple[str, int]]:
        """While holding: (topic path, sequence number) of each message published since the last call."""
        raise NotImplementedError(f"{type(self).__name__} delivers in one order already")

    def call(self, topic: Topic, msg: Message, service: str, timeout: float) -> Message | None:
        """Query one service with a message; its answer, or None."""
        raise NotImplementedError(f"{type(self).__name__} has no calls")

    def serve_call(self, topic: Topic, handler: Callable[[Message], Message], service: str) -> None:
        """Answer ``call``s on the topic's key with ``handler(request)``."""
        raise NotImplementedError(f"{type(self).__name__} has no calls")

    @abstractmethod
    def declare_alive(self, service: str) -> None:
        """Hold a liveliness token at ``sge/<robot>/health/<service>`` while this bus is open."""

    @abstractmethod
    def alive(self, timeout: float = 1.0) -> set[str]:
        """Names of the services whose liveliness token is present now."""

    @abstractmethod
    def on_presence(self, handler: Callable[[str, bool], None]) -> None:
        """Call ``handler(service, alive)`` when a service appears or vanishes."""

    @abstractmethod
    def timer(self, period: float, callback: Callable[[], None]) -> None:
        """Call ``callback`` every ``period`` seconds of bus time."""

    @abstractmethod
    def now(self) -> float:
        """Bus time: monotonic wall clock on Zenoh, virtual time on the in-memory bus."""

    @abstractmethod
    def spin(self, should_stop: Callable[[], bool], max_seconds: float | None = None) -> None:
        """Deliver messages and fire timers on this thread until ``should_stop()`` or the time is up."""

    def close(self) -> None:  # noqa: B027 - optional hook
        pass
