"""What a lock-stepped simulator keeps track of, without a bus (``sim_bridge.node`` asks and answers).

``lockstep.order: exact``: the in-memory bus's delivery order, kept for services in other processes.
The in-memory hub keeps one FIFO of deliveries: a publication appends one entry per subscriber, in
the order the subscribers subscribed, except that a sensor subscription whose entry is still waiting
only has its sample replaced (latest wins). ``Sequence`` keeps that FIFO with each message named by
its topic path and its publisher's sequence number on it, and hands each service its next run of
entries to handle; what a service publishes meanwhile joins the FIFO as the hub would append it.
Same order, same handlers: the same mission as in memory, message for message.

Handed ahead (``publishers`` given): a service's later entries go in the same dispatch as its current
run when nothing before their place can change them (a message named by number, or a sample that no
service with an entry in front of it publishes); what it published after each joins the FIFO at that
entry's place. A service sees only its own entries, in their order, and what the others publish
meanwhile joins the FIFO behind them, so the mission is the same with fewer round trips.

A service killed mid-step comes back with its saved state only: what it was handed and had not yet
answered with a publication (a depth image waiting for its labels) is lost with the process, so it is
first handed the sensor samples among them again, as a late joiner's history gives them (``restarted``).

``lockstep.order: settle``: ``Baseline``, what each service lagged behind each topic when the clock
started, against which a step is settled.
"""

from __future__ import annotations

from collections import Counter, deque
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass

from schemas.keys import CONFIG, TOPICS, Stream

Item = tuple[str, int]  # (topic path, the publisher's sequence number on it)
# (service, groups of items in order) -> what it published after each group; None: it is down
Dispatch = Callable[[str, list[list[Item]]], list[list[Item]] | None]


@dataclass(frozen=True)
class _Handled:
    """An entry handed ahead of its place: what its service published after it, to join the FIFO there."""

    service: str
    published: list[Item]


class Sequence:
    def __init__(self, subscribers: dict[str, list[str]], sensor_paths: Iterable[str],
                 publishers: Mapping[str, Iterable[str]] | None = None):
        self.subscribers = subscribers  # topic path -> services, in the order they subscribed
        self.sensor_paths = frozenset(sensor_paths)
        # sensor path -> the services whose handlers publish it (a path not here: anyone's might); None:
        # nothing is handed ahead
        self.publishers = None if publishers is None else {path: set(names) for path, names in publishers.items()}
        self.undeclared = 0  # sensor samples published by a service not listed as a publisher of them
        self._fifo: deque[tuple[str, str, int | None] | _Handled] = deque()  # service, path, seq (None: latest)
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
    def taking(cls, takes: Mapping[str, Iterable[str]], publishers: Mapping[str, Iterable[str]] | None = None) -> Sequence:
        """From what each service takes (topic paths), the services in the order they subscribe in memory;
        configuration updates stay outside the sequence (each service takes them at once)."""
        subscribers: dict[str, list[str]] = {}
        for name, taken in takes.items():
            for path in taken:
                if path != CONFIG.path:
                    subscribers.setdefault(path, []).append(name)
        return cls(subscribers, (t.path for t in TOPICS if t.stream is Stream.SENSOR), publishers)

    def restarted(self, service: str) -> int:
        """The service came back without its memory: first hand it again the sensor samples it had taken
        without publishing since, but where one is waiting for it already (latest wins)."""
        waiting = {entry[1] for entry in self._fifo if not isinstance(entry, _Handled) and entry[0] == service}
        again = {path: seq for path, seq in self._unanswered.pop(service, {}).items() if path not in waiting}
        self._fifo.extendleft((service, path, seq) for path, seq in reversed(again.items()))
        return len(again)

    @property
    def pending(self) -> bool:
        return bool(self._fifo)

    def run(self, dispatch: Dispatch, until: Callable[[], bool] | None = None) -> None:
        """Deliver until nothing is waiting (or ``until()`` holds); consecutive entries for one service go
        in one dispatch (what it publishes joins the end of the FIFO, so they are handled as one by one),
        with its entries handed ahead as later groups. A service that is down stops the run with its
        entries back in front (``pending``): ``run`` again once it is back."""
        while self._fifo and not (until and until()):
            if isinstance(self._fifo[0], _Handled):
                self.published(self._fifo.popleft().published)
                continue
            service, items = self._fifo[0][0], []
            while self._fifo and not isinstance(self._fifo[0], _Handled) and self._fifo[0][0] == service:
                _, path, seq = self._fifo.popleft()
                items.append((path, self._latest.pop((service, path)) if seq is None else seq))
            ahead = self._ahead(service)
            groups = [items, *([self._item(service, self._fifo[k])] for k in ahead)]
            published = dispatch(service, groups)
            if published is None:
                self._fifo.extendleft((service, path, seq) for path, seq in reversed(items))
                return
            for k, out in zip(ahead, published[1:], strict=True):
                if self._fifo[k][2] is None:
                    del self._latest[(service, self._fifo[k][1])]
                self._fifo[k] = _Handled(service, out)
            self._answered(service, groups, published)
            self.published(published[0])

    def _item(self, service: str, entry: tuple[str, str, int | None]) -> Item:
        _, path, seq = entry
        return path, self._latest[(service, path)] if seq is None else seq

    def _ahead(self, service: str) -> list[int]:
        """FIFO positions of the service's next entries that can go in this dispatch, in order, up to the
        first that could still change before its place: a sample on a path that an entry in front of it
        (or the service's own run) may publish, or has published and is still to put in the FIFO."""
        if self.publishers is None:
            return []
        ahead, services, published = [], {service}, set()  # in front: who is still to handle, what is to come
        for k, entry in enumerate(self._fifo):
            if isinstance(entry, _Handled):
                published.update(path for path, _ in entry.published)
            elif entry[0] != service:
                services.add(entry[0])
            elif entry[2] is not None or self._unchanged(entry[1], services, published):
                ahead.append(k)
            else:
                break
        return ahead

    def _unchanged(self, path: str, services: set[str], published: set[str]) -> bool:
        """No one in front can replace the waiting sample on ``path`` (see ``_ahead``)."""
        return path in self.publishers and path not in published and self.publishers[path].isdisjoint(services)

    def _answered(self, service: str, groups: list[list[Item]], published: list[list[Item]]) -> None:
        """Count what was handed; remember the sensor samples it took since it last published (``restarted``),
        and learn a publisher that was not listed (counted: what was handed ahead of it may be out of order)."""
        unanswered = self._unanswered.setdefault(service, {})
        for items, out in zip(groups, published, strict=True):
            self.delivered += len(items)
            for path, _ in out:
                if self.publishers is not None and path in self.publishers and service not in self.publishers[path]:
                    self.publishers[path].add(service)
                    self.undeclared += 1
            if out:
                unanswered.clear()
            else:
                unanswered.update((path, seq) for path, seq in items if path in self.sensor_paths)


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
