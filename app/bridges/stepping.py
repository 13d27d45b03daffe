"""A replay that keeps step with the services it drives, as a lock-stepped simulator does (``sim_bridge.lockstep``).

The services run with ``sequenced: true``: their buses hold what arrives until told what to handle. The
replay publishes recorded messages in file order into the in-memory bus's delivery order (``Sequence``)
and hands each service its messages from there, so every service handles every message it takes, whatever
the rate: ``--rate`` becomes a cap, and the rate achieved is what the slowest service allows. What those
services publish themselves (their outputs, their diagnostics) is left out of the replay: they publish it
anew, and the place of each such recorded message says how far they had got live at that point:

- at a recorded output of theirs, they are run until they have published as many on its topic as the
  recording holds so far (so a recorded message after it, a supervisor's answer, comes after it again);
- at the next frame of a stream already published since the last such point (the simulator's next
  step, a bag's next image), everything waiting is delivered first, as a step ends live.
"""

from __future__ import annotations

import sys
from collections import Counter

from app.services import EXTRAS, SERVICES
from schemas import Sequenced
from schemas.keys import DELIVER, SYNC, Topic
from sim_bridge.lockstep import Item, Sequence

CALL_TIMEOUT_S = 60.0  # a service's first frame compiles for seconds on a fresh clone (sim_bridge's lockstep too)
SYNC_TIMEOUT_S = 5.0
MISSION_ORDER = [*SERVICES, *EXTRAS]


class NotSequenced(RuntimeError):
    """A service to keep step with does not answer as a sequenced service does."""


class Stepper:
    def __init__(self, bus, services: list[str], publishers: dict[Topic, tuple[str, ...]]):
        self.bus, self.services, self.publishers = bus, frozenset(services), publishers
        self.lost: Counter[str] = Counter()  # service -> messages it did not answer for
        self.dispatches = 0
        self.recorded: Counter[str] = Counter()  # topic path -> the services' outputs the recording held so far
        self.produced: Counter[str] = Counter()  # topic path -> what they have published in this replay
        replies = {r.service: r for r in bus.request_each(SYNC, services, SYNC_TIMEOUT_S)}
        if missing := [name for name in services if name not in replies]:
            raise NotSequenced(f"{', '.join(missing)} did not say what it takes within {SYNC_TIMEOUT_S:.0f} s")
        if free := [name for name in services if bus.call(DELIVER, Sequenced(), name, SYNC_TIMEOUT_S) is None]:
            raise NotSequenced(f"{', '.join(free)} does not take deliveries: start it with sequenced: true "
                               f"(SGE_<SERVICE>_SEQUENCED=true)")
        bus.hold()  # its publishers keep copies and it remembers what it published, by number
        bus.published_since()
        self.sequence = Sequence.taking({name: replies[name].taken for name in sorted(services, key=MISSION_ORDER.index)})
        self._paths: set[str] = set()  # published since everything waiting was last delivered

    def replaces(self, topic: Topic, service: str | None) -> bool:
        """A recorded message one of the services publishes itself when it runs (left out of the replay)."""
        return service in self.services or not self.services.isdisjoint(self.publishers.get(topic, ()))

    def before(self, topic: Topic) -> None:
        """Before a recorded message is published: deliver what the services have to handle first."""
        if topic.path in self._paths:
            self.flush()
        self._paths.add(topic.path)

    def left_out(self, topic: Topic) -> None:
        """A recorded output of the services: run them until they have published as much of it."""
        if topic.per_service:
            return  # their diagnostics: sent on their timers, not a place in the sequence
        self.recorded[topic.path] += 1
        self.sequence.published(self.bus.published_since())
        self.sequence.run(self._dispatch, until=lambda: self.produced[topic.path] >= self.recorded[topic.path])

    def flush(self) -> None:
        """Deliver everything waiting, and what that publishes, until nothing is left."""
        self._paths.clear()
        self.sequence.published(self.bus.published_since())
        self.sequence.run(self._dispatch)

    def _dispatch(self, service: str, groups: list[list[Item]]) -> list[list[Item]]:
        """Nothing is handed ahead here (``Sequence.publishers`` None): one group."""
        (items,) = groups
        self.dispatches += 1
        reply = self.bus.call(DELIVER, Sequenced(items=items, wait_s=CALL_TIMEOUT_S / 4), service, CALL_TIMEOUT_S)
        if reply is None:
            self.lost[service] += len(items)
            print(f"sge replay: {service} did not answer within {CALL_TIMEOUT_S:.0f} s (is it down?): "
                  f"{self.lost[service]} messages lost so far", file=sys.stderr)
            return [[]]
        self.produced.update(path for path, _ in reply.items)
        return [reply.items]
