"""What a lock-stepped simulator keeps track of, without a bus (``sim_bridge.node`` asks and answers).

``lockstep.order: exact``: the in-memory bus's delivery order, kept for services in other processes.
The in-memory hub keeps one FIFO of deliveries: a publication appends one entry per subscriber, in
the order the subscribers subscribed, except that a sensor subscription whose entry is still waiting
only has its sample replaced (latest wins). ``Sequence`` keeps that FIFO with each message named by
its topic path and its publisher's sequence number on it, and hands each service its next run of
entries to handle; what a service publishes meanwhile joins the FIFO as the hub would append it.
Same order, same handlers: the same mission as in memory, message for message. A service killed
mid-step comes back with its saved state only: what it was handed and had not yet answered with a
publication (a depth image waiting for its labels) is lost with the process, so it is first handed
the sensor samples among them again, as a late joiner's history gives them (``restarted``).

``lockstep.order: settle``: ``Baseline``, what each service lagged behind each topic when the clock
started, against which a step is settled.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from schemas.keys import CONFIG, TOPICS, Stream

Item = tuple[str, int]  # (topic path, the publisher's sequence number on it)
Dispatch = Callable[[str, list[Item]], list[Item] | None]  # (service, items) -> what it published; None: down


class Sequence:
    def __init__(self, subscribers: dict[str, list[str]], sensor_paths: Iterable[str]):
        self.subscribers = subscribers  # topic path -> services, in the order they subscribed
        self.sensor_paths = frozenset(sensor_paths)
        self._fifo: deque[tuple[str, str, int | None]] = deque()  # service, path, seq (None: latest)
        self._latest: dict[tuple[str, str], int] = {}  # a sensor entry waiting: its newest sample
        self._unanswered: dict[str, dict[str, int]] = {}  # service -> sensor samples taken since it published
        self.delivered = 0
        self.overwritten = 0

    def published(self, items: Iterable[Item]) -> None:
        for path, seq in items:
            sensor = path in self.sensor_paths
            for service in self.subscribers.get(path, ()):
                if not sensor:
                    self._fifo.append((service, path, seq))
                    continue
                if (service, path) in self._latest:
                    self.overwritten += 1
                else:
                    self._fifo.append((service, path, None))
                self._latest[(service, path)] = seq

    @classmethod
    def taking(cls, takes: Mapping[str, Iterable[str]]) -> Sequence:
        """From what each service takes (topic paths), the services in the order they subscribe in memory;
        configuration updates stay outside the sequence (each service takes them at once)."""
        subscribers: dict[str, list[str]] = {}
        for name, taken in takes.items():
            for path in taken:
                if path != CONFIG.path:
                    subscribers.setdefault(path, []).append(name)
        return cls(subscribers, (t.path for t in TOPICS if t.stream is Stream.SENSOR))

    def restarted(self, service: str) -> int:
        """The service came back without its memory: first hand it again the sensor samples it had taken
        without publishing since, but where one is waiting for it already (latest wins)."""
        waiting = {path for name, path, _ in self._fifo if name == service}
        again = {path: seq for path, seq in self._unanswered.pop(service, {}).items() if path not in waiting}
        self._fifo.extendleft((service, path, seq) for path, seq in reversed(again.items()))
        return len(again)

    @property
    def pending(self) -> bool:
        return bool(self._fifo)

    def run(self, dispatch: Dispatch, until: Callable[[], bool] | None = None) -> None:
        """Deliver until nothing is waiting (or ``until()`` holds); consecutive entries for one service go
        in one dispatch (what it publishes joins the end of the FIFO, so they are handled as one by one).
        A service that is down stops the run with its entries back in front (``pending``): ``run`` again
        once it is back."""
        while self._fifo and not (until and until()):
            service, items = self._fifo[0][0], []
            while self._fifo and self._fifo[0][0] == service:
                _, path, seq = self._fifo.popleft()
                items.append((path, self._latest.pop((service, path)) if seq is None else seq))
            published = dispatch(service, items)
            if published is None:
                self._fifo.extendleft((service, path, seq) for path, seq in reversed(items))
                return
            self.delivered += len(items)
            unanswered = self._unanswered.setdefault(service, {})
            if published:
                unanswered.clear()
            else:
                unanswered.update((path, seq) for path, seq in items if path in self.sensor_paths)
            self.published(published)


@dataclass(frozen=True)
class Baseline:
    """What each service lagged behind each topic when the clock started (see SimNode._settle)."""

    lags: dict[tuple[str, str], int]  # (service, topic): sent by all minus taken by it
    sent: Counter  # topic: sent by all, for a topic a service takes for the first time later

    def expected(self, key: tuple[str, str]) -> int:
        """A topic first taken after the baseline: whatever had been sent on it before was missed."""
        return self.lags.get(key, self.sent[key[1]])

    def holds(self, lags: dict[tuple[str, str], int]) -> bool:
        return all(lag == self.expected(key) for key, lag in lags.items())

    def off(self, lags: dict[tuple[str, str], int]) -> list[str]:
        return [f"{name} {path} {lag - self.expected((name, path)):+d}"
                for (name, path), lag in sorted(lags.items()) if lag != self.expected((name, path))]
