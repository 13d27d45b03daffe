"""How a lock-stepped replay cuts the recording into batches, and what it leaves out (no transport)."""

from __future__ import annotations

import pytest

from app.access import PUBLISHERS
from app.bridges.stepping import NotSequenced, Stepper
from schemas import Header, Sequenced, SyncReply
from schemas.keys import CANDIDATES, CLOCK, DEPTH, DIAGNOSTICS, LABELS, ODOM, PLAN, RGB, WAYPOINTS


class FakeBus:
    """What the stepper asks of a bus: who takes what, and whether each takes deliveries."""

    def __init__(self, takes: dict[str, list[str]], sequenced: set[str]):
        self.takes, self.sequenced = takes, sequenced
        self.held = False

    def request_each(self, topic, services, timeout):
        return [SyncReply(header=Header(stamp=0.0), service=s, taken=dict.fromkeys(self.takes[s], 0)) for s in services]

    def call(self, topic, msg, service, timeout):
        return Sequenced() if service in self.sequenced else None

    def hold(self):
        self.held = True

    def published_since(self):
        return []


def stepper(services=("sampler", "planner"), sequenced=None) -> Stepper:
    takes = {"sampler": [LABELS.path, DEPTH.path, ODOM.path, CLOCK.path], "planner": [WAYPOINTS.path, ODOM.path]}
    return Stepper(FakeBus(takes, set(services) if sequenced is None else sequenced), list(services), PUBLISHERS)


def test_everything_waiting_is_delivered_before_the_next_frame_of_a_stream():
    s = stepper()
    flushed, flush = [], s.flush
    recording = [RGB, DEPTH, CLOCK, LABELS, ODOM, RGB, DEPTH, CLOCK, LABELS, LABELS]
    for i, topic in enumerate(recording):
        s.flush = lambda i=i: (flushed.append(i), flush())
        s.before(topic)
    # the simulator's next step, and a stream's next frame in between (the second labels)
    assert flushed == [5, 9]


def test_at_a_recorded_output_the_services_run_until_they_have_published_as_much(monkeypatch):
    s = stepper()
    runs = []
    monkeypatch.setattr(s.sequence, "run", lambda dispatch, until=None: runs.append(until()))
    s.produced[CANDIDATES.path] = 1
    s.left_out(CANDIDATES)  # the first recorded candidates: one published already, nothing to run
    s.left_out(CANDIDATES)  # the second: run until a second one is out
    s.left_out(DIAGNOSTICS)  # a service's diagnostics: on its timer, no place in the sequence
    assert runs == [True, False]
    assert s.recorded == {CANDIDATES.path: 2}


def test_the_sequence_follows_who_takes_what_in_the_order_the_services_are_named():
    s = stepper()
    assert s.sequence.subscribers[ODOM.path] == ["sampler", "planner"]
    assert s.sequence.subscribers[LABELS.path] == ["sampler"]
    assert s.bus.held


def test_what_the_stepped_services_publish_is_left_out_of_the_replay():
    s = stepper()
    assert s.replaces(CANDIDATES, None) and s.replaces(PLAN, None)
    assert s.replaces(DIAGNOSTICS, "sampler") and not s.replaces(DIAGNOSTICS, "supervisor")
    assert not s.replaces(RGB, None) and not s.replaces(LABELS, None) and not s.replaces(WAYPOINTS, None)


def test_a_service_that_takes_no_deliveries_is_refused_by_name():
    with pytest.raises(NotSequenced, match="planner does not take deliveries.*sequenced: true"):
        stepper(sequenced={"sampler"})
