"""Zenoh, in the one module that imports it: a session opened from configuration, and the bus over it.

Zenoh callbacks only hand bytes to an inbox; handlers run in ``spin``. Sensor streams keep the latest
sample per subscription (a ring of one, latest wins) and are published with congestion control DROP;
control streams are a FIFO drained in order and published with BLOCK, so goals, plans and taboo
updates are never lost. Every publication carries its sequence number on its topic from this bus
(an attachment), by which a sequencing simulator names it: a bus that ``hold``s keeps what arrives
until ``handle_held`` is told which messages to handle, in which order. Such a bus publishes through
zenoh-ext's advanced publishers, each keeping its last samples, and subscribes with their history: a
service restarted mid-mission still gets what was sent to it before it had subscribed.
"""

from __future__ import annotations

import heapq
import itertools
import json
import logging
import struct
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path

import zenoh
from zenoh import ext as zenoh_ext
from zenoh import shm

from schemas import Message, encode
from schemas.codec import encode_into
from schemas.keys import HEALTH, Stream, Topic
from sge.bus.base import Bus, Handler, RawHandler, worth_logging
from sge.settings import ZenohSettings

TransportError = zenoh.ZError  # what opening a session or a query raises
_SEQ = struct.Struct("<Q")  # a publication's attachment: its sequence number on its topic, from this bus
_CACHED = {Stream.SENSOR: 1, Stream.CONTROL: 16}  # samples a held bus's publisher keeps (more than a step sends)
log = logging.getLogger("sge.bus")


def zenoh_config(settings: ZenohSettings) -> zenoh.Config:
    config = zenoh.Config.from_file(str(settings.config_file)) if settings.config_file else zenoh.Config()
    config.insert_json5("mode", json.dumps(settings.mode))
    if settings.connect:
        config.insert_json5("connect/endpoints", json.dumps(settings.connect))
    if settings.listen:
        config.insert_json5("listen/endpoints", json.dumps(settings.listen))
    config.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
    config.insert_json5("transport/shared_memory/enabled", json.dumps(settings.shared_memory))
    config.insert_json5("timestamping/enabled", "true")  # an advanced publisher's cache needs timestamps
    tls = settings.tls
    if tls.root_ca_certificate:
        config.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(tls.root_ca_certificate)))
    if tls.certificate and tls.private_key:
        for side in ("listen", "connect"):
            config.insert_json5(f"transport/link/tls/{side}_certificate", json.dumps(str(tls.certificate)))
            config.insert_json5(f"transport/link/tls/{side}_private_key", json.dumps(str(tls.private_key)))
    if tls.enable_mtls:
        config.insert_json5("transport/link/tls/enable_mtls", "true")
    return config


def listen_endpoints(path: Path) -> list[str]:
    """The endpoints a Zenoh JSON5 file listens on (a list, or the router's of a per-mode mapping)."""
    try:
        endpoints = json.loads(zenoh.Config.from_file(str(path)).get_json("listen/endpoints"))
    except zenoh.ZError as e:
        raise ValueError(f"cannot read Zenoh config {path}: {e}") from e
    return list(endpoints.get("router", []) if isinstance(endpoints, dict) else endpoints or [])


def start_zenoh_log(directives: str) -> None:
    """Zenoh's own log, on standard output, at these tracing directives (``RUST_LOG`` wins if set)."""
    zenoh.init_log_from_env_or(directives)


def open_session(settings: ZenohSettings) -> zenoh.Session:
    return zenoh.open(zenoh_config(settings))


_QOS = {
    Stream.SENSOR: dict(congestion_control=zenoh.CongestionControl.DROP, priority=zenoh.Priority.DATA),
    Stream.CONTROL: dict(
        congestion_control=zenoh.CongestionControl.BLOCK, priority=zenoh.Priority.INTERACTIVE_HIGH, express=True
    ),
}


class _Subscription:
    def __init__(self, topic: Topic, handler: Handler):
        self.topic, self.handler = topic, handler
        self.ring: tuple[str, bytes] | None = None


class ZenohBus(Bus):
    def __init__(self, robot: str, settings: ZenohSettings | None = None):
        super().__init__(robot)
        self.settings = settings or ZenohSettings()
        self.session = open_session(self.settings)
        self._shm: shm.ShmProvider | None = None
        self._shm_broken = not self.settings.shared_memory
        self._cv = threading.Condition()
        self._fifo: deque[Callable[[], None]] = deque()
        self._ready: deque[_Subscription] = deque()  # ring subscriptions with a sample waiting
        self._idle: deque[Callable[[], None]] = deque()  # queries answered once nothing else is waiting
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._entities: list = []
        self._timers: list[tuple[float, int, float, Callable[[], None]]] = []
        self._seq = itertools.count()
        self._presence_handlers: list[Callable[[str, bool], None]] = []
        self._presence_sub = None
        self._held: dict[str, dict[int, tuple[_Subscription, str, bytes]]] | None = None  # see hold()
        self._exempt: frozenset[str] = frozenset()
        self._published: list[tuple[str, int]] = []
        # A restarted publisher's numbers continue past its predecessor's, so a subscriber never takes
        # a sample of the old one for a new one: they count from the microsecond the bus opened.
        self._seq_base = time.time_ns() // 1000

    def _post(self, work: Callable[[], None]) -> None:
        with self._cv:
            self._fifo.append(work)
            self._cv.notify()

    def publish(self, topic: Topic, msg: Message, service: str | None = None) -> None:
        key = self.key(topic, service)
        pub = self._publishers.get(key)
        if pub is None:
            pub = self._publishers[key] = self._declare_publisher(key, topic.stream)
        count = self.counters[f"published.{topic.path}"] + 1
        pub.put(encode_into(msg, self._buffer), attachment=_SEQ.pack(self._seq_base + count))
        self.counters[f"published.{topic.path}"] = count
        if self._held is not None:
            self._published.append((topic.path, self._seq_base + count))

    def _declare_publisher(self, key: str, stream: Stream):
        if self._held is None:
            return self.session.declare_publisher(key, **_QOS[stream])
        cache = zenoh_ext.CacheConfig(_CACHED[stream])
        return zenoh_ext.declare_advanced_publisher(self.session, key, cache=cache, publisher_detection=True, **_QOS[stream])

    def _buffer(self, size: int) -> bytearray | shm.ZShmMut:
        """Where a message of ``size`` bytes is encoded: SHM when large and available, else plain bytes."""
        if size < self.settings.shm_threshold_bytes or self._shm_broken:
            return bytearray(size)
        try:
            if self._shm is None:
                self._shm = shm.ShmProvider.default_backend(self.settings.shm_pool_bytes)
            buffer = self._shm.alloc(size, shm.GarbageCollect())
        except zenoh.ZError:
            self.counters["shm.alloc_failed"] += 1
            self._shm_broken = self._shm is None  # no provider at all: stop trying
            return bytearray(size)
        self.counters["shm.published"] += 1
        return buffer

    def subscribe(self, topic: Topic, handler: Handler, service: str | None = None) -> None:
        self._subscribed(topic)
        sub = _Subscription(topic, handler)

        def deliver(key: str, payload: bytes) -> None:
            msg = self._decode(topic, key, payload)
            if msg is not None:
                handler(msg)

        def on_sample(sample: zenoh.Sample) -> None:
            key, payload = str(sample.key_expr), sample.payload.to_bytes()
            if self._held is not None and topic.path not in self._exempt:
                self._keep(sub, key, payload, sample.attachment)
                return
            if topic.stream is Stream.CONTROL:
                self._post(lambda: deliver(key, payload))
                return
            with self._cv:
                if sub.ring is None:
                    self._ready.append(sub)
                else:
                    self.counters[f"overwritten.{topic.path}"] += 1
                sub.ring = (key, payload)
                self._cv.notify()

        sub.deliver = deliver
        key = self.key(topic, service)
        if self._held is not None and topic.path not in self._exempt:
            history = zenoh_ext.HistoryConfig(detect_late_publishers=True)
            self._entities.append(zenoh_ext.declare_advanced_subscriber(self.session, key, on_sample, history=history))
        else:
            self._entities.append(self.session.declare_subscriber(key, on_sample))

    def subscribe_raw(self, pattern: str, handler: RawHandler) -> None:
        def on_sample(sample: zenoh.Sample) -> None:
            key, payload = str(sample.key_expr), sample.payload.to_bytes()
            attachment = None if sample.attachment is None else sample.attachment.to_bytes()
            published = None if sample.timestamp is None else sample.timestamp.get_time_as_ntp64().as_nanos()
            self._post(lambda: handler(key, payload, attachment, published))

        self._entities.append(self.session.declare_subscriber(pattern, on_sample))

    def publish_raw(self, key: str, payload: bytes, attachment: bytes | None = None,
                    stream: Stream = Stream.CONTROL) -> None:
        pub = self._publishers.get(key)
        if pub is None:
            pub = self._publishers[key] = self.session.declare_publisher(key, **_QOS[stream])
        pub.put(payload, attachment=attachment)

    def declare_token(self, key: str) -> None:
        self._entities.append(self.session.liveliness().declare_token(key))

    def session_id(self) -> str:
        return str(self.session.info.zid())

    def hold(self, exempt: frozenset[str] = frozenset()) -> None:
        self._held, self._exempt = {}, exempt

    def _keep(self, sub: _Subscription, key: str, payload: bytes, attachment) -> None:
        """Keep a sample under its sequence number; one without a valid number can never be asked for."""
        try:
            (seq,) = _SEQ.unpack(attachment.to_bytes())
        except (AttributeError, struct.error):
            counter = f"dropped.unsequenced.{sub.topic.path}"
            self.counters[counter] += 1
            if worth_logging(self.counters[counter]):
                log.warning("dropped a message on %s without a sequence number: a sequenced bus needs one [%s #%d]",
                            key, counter, self.counters[counter])
            return
        with self._cv:
            self._held.setdefault(sub.topic.path, {})[seq] = (sub, key, payload)
            self._cv.notify_all()

    def handle_held(self, items: list[tuple[str, int]], wait_s: float) -> None:
        for path, seq in items:
            end = time.monotonic() + wait_s
            with self._cv:
                held = self._held.setdefault(path, {})
                while seq not in held and self._cv.wait(max(end - time.monotonic(), 0)):
                    pass
                found = held.pop(seq, None)
                for older in [s for s in held if s < seq]:
                    del held[older]
                    self.counters[f"overwritten.{path}"] += 1
            if found is None:
                counter = f"dropped.never_arrived.{path}"
                self.counters[counter] += 1
                if worth_logging(self.counters[counter]):
                    log.warning("message %d on %s did not arrive within %.1f s [%s #%d]", seq, path, wait_s,
                                counter, self.counters[counter])
                continue
            sub, key, payload = found
            sub.deliver(key, payload)

    def published_since(self) -> list[tuple[str, int]]:
        out, self._published = self._published, []
        return out

    def call(self, topic: Topic, msg: Message, service: str, timeout: float) -> Message | None:
        replies = self._replies(topic, [self.session.get(self.key(topic, service), payload=encode(msg), timeout=timeout)])
        return replies[0] if replies else None

    def serve_call(self, topic: Topic, handler: Callable[[Message], Message], service: str) -> None:
        key = self.key(topic, service)

        def answer(query: zenoh.Query) -> None:
            request = None if query.payload is None else self._decode(topic, key, query.payload.to_bytes())
            if request is not None:
                query.reply(key, encode(handler(request)))

        def on_query(query: zenoh.Query) -> None:
            self._post(lambda: answer(query))

        self._entities.append(self.session.declare_queryable(key, on_query))

    def serve(self, topic: Topic, handler: Callable[[], Message | None], service: str | None = None,
              when_idle: bool = False) -> None:
        key = self.key(topic, service)
        inbox = self._idle if when_idle else self._fifo

        def answer(query: zenoh.Query) -> None:
            if (msg := handler()) is not None:
                query.reply(key, encode(msg))

        def on_query(query: zenoh.Query) -> None:
            with self._cv:
                inbox.append(lambda: answer(query))
                self._cv.notify()

        self._entities.append(self.session.declare_queryable(key, on_query))

    def request(self, topic: Topic, timeout: float = 1.0, service: str | None = None) -> list[Message]:
        return self._replies(topic, [self.session.get(self.key(topic, service), timeout=timeout)])

    def request_each(self, topic: Topic, services: list[str], timeout: float = 1.0) -> list[Message]:
        pending = [self.session.get(self.key(topic, service), timeout=timeout) for service in services]
        return self._replies(topic, pending)

    def _replies(self, topic: Topic, pending: list) -> list[Message]:
        replies = []
        for handler in pending:
            for reply in handler:
                if reply.ok is not None:
                    msg = self._decode(topic, str(reply.ok.key_expr), reply.ok.payload.to_bytes())
                    if msg is not None:
                        replies.append(msg)
        return replies

    def linked(self) -> bool:
        """Whether this session reaches a router or another peer now."""
        info = self.session.info
        return bool(list(info.routers_zid()) or list(info.peers_zid()))

    def declare_alive(self, service: str) -> None:
        self.declare_token(HEALTH.format(robot=self.robot, service=service))

    def alive(self, timeout: float = 1.0) -> set[str]:
        pattern = HEALTH.format(robot=self.robot, service="*")
        replies = self.session.liveliness().get(pattern, timeout=timeout)
        return {str(r.ok.key_expr).rsplit("/", 1)[1] for r in replies if r.ok is not None}

    def on_presence(self, handler: Callable[[str, bool], None]) -> None:
        self._presence_handlers.append(handler)
        if self._presence_sub is not None:
            return

        def on_token(sample: zenoh.Sample) -> None:
            service, up = str(sample.key_expr).rsplit("/", 1)[1], sample.kind == zenoh.SampleKind.PUT
            self._post(lambda: [h(service, up) for h in self._presence_handlers])

        pattern = HEALTH.format(robot=self.robot, service="*")
        self._presence_sub = self.session.liveliness().declare_subscriber(pattern, on_token, history=True)

    def timer(self, period: float, callback: Callable[[], None]) -> None:
        if period <= 0:
            raise ValueError(f"timer period must be positive, got {period}")
        heapq.heappush(self._timers, (time.monotonic() + period, next(self._seq), period, callback))

    def now(self) -> float:
        return time.monotonic()

    def _next_work(self, deadline: float) -> Callable[[], None] | None:
        """Control messages first, then sensor samples, then what waits for idleness; None at the deadline."""
        with self._cv:
            while not self._fifo and not self._ready and not self._idle:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or not self._cv.wait(remaining):
                    return None
            if self._fifo:
                return self._fifo.popleft()
            if not self._ready:
                return self._idle.popleft()
            sub = self._ready.popleft()
            key, payload = sub.ring
            sub.ring = None
        return lambda: sub.deliver(key, payload)

    def _fire_timer(self, now: float, busy: bool) -> bool:
        """Fire the next timer if it is due; while messages wait, only once it is a whole period late
        (messages before timers, as on the in-memory bus, without starving a timer)."""
        if not self._timers or self._timers[0][0] > now:
            return False
        due, _, period, callback = self._timers[0]
        if busy and due + period > now:
            return False
        heapq.heapreplace(self._timers, (max(due + period, now), next(self._seq), period, callback))
        callback()
        return True

    def spin(self, should_stop: Callable[[], bool], max_seconds: float | None = None) -> None:
        end = float("inf") if max_seconds is None else time.monotonic() + max_seconds
        while not should_stop() and (now := time.monotonic()) < end:
            work = self._next_work(now)  # what is waiting already, without waiting
            if self._fire_timer(now, busy=work is not None) or work is not None:
                if work is not None:
                    work()
                continue
            work = self._next_work(min(end, self._timers[0][0] if self._timers else end, now + 0.1))
            if work is not None:
                work()

    def close(self) -> None:
        for entity in self._entities + list(self._publishers.values()):
            entity.undeclare()
        self._entities.clear()
        self._publishers.clear()
        self.session.close()
