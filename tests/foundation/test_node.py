"""What every node shares: the counted, throttled log of a repeated event, the stop flag, and the answer to a
sequencing simulator's delivery."""

import logging
import os
import signal

from schemas import Header, Sequenced
from sge.bus import MemoryHub
from sge.node import Node
from sge.runtime import StopRequest
from sge.settings import ServiceSettings


class Quiet(Node):
    name = "quiet"


def test_a_repeated_event_is_counted_every_time_and_logged_at_1_10_100(caplog):
    node = Quiet(MemoryHub().bus(), ServiceSettings())
    with caplog.at_level(logging.INFO, logger="sge.quiet"):
        for i in range(1, 251):
            node.count("dropped.bad_frame", "dropped frame %d", i)
    assert node.counters["dropped.bad_frame"] == 250
    assert [r.getMessage() for r in caplog.records] == [
        f"dropped frame {n} [dropped.bad_frame #{n}]" for n in (1, 10, 100)
    ]
    assert {r.levelno for r in caplog.records} == {logging.WARNING}


def test_each_counter_is_throttled_on_its_own(caplog):
    node = Quiet(MemoryHub().bus(), ServiceSettings())
    with caplog.at_level(logging.DEBUG, logger="sge.quiet"):
        node.count("dropped.a", "a")
        node.count("dropped.b", "b", level=logging.DEBUG)
    assert [(r.getMessage(), r.levelno) for r in caplog.records] == [
        ("a [dropped.a #1]", logging.WARNING), ("b [dropped.b #1]", logging.DEBUG)
    ]


def test_stop_request_is_set_by_sigterm_and_names_it():
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)
    try:
        stop = StopRequest("test")
        assert not stop.is_set()
        os.kill(os.getpid(), signal.SIGTERM)
        assert stop.wait(5.0) and stop.signal_name == "SIGTERM"
    finally:
        signal.signal(signal.SIGTERM, before[0])
        signal.signal(signal.SIGINT, before[1])


class Held:
    """A holding bus's two calls for a delivery: what each handled message publishes is given."""

    def __init__(self, outputs: dict):
        self.outputs, self.handled, self.pending = outputs, [], []

    def handle_held(self, items, wait_s):
        self.handled.append(list(items))
        self.pending += [out for item in items for out in self.outputs.get(tuple(item), [])]

    def published_since(self):
        out, self.pending = self.pending, []
        return out


def test_a_delivery_is_answered_group_by_group_and_one_whose_groups_do_not_fit_is_handled_as_one():
    bus, held = MemoryHub().bus(), Held({("labels", 1): [("candidates", 4)]})
    bus.handle_held, bus.published_since = held.handle_held, held.published_since
    node = Quiet(bus, ServiceSettings())
    reply = node._deliver(Sequenced.grouped([[("labels", 1)], [("clock", 2)]]))
    assert reply.split() == [[("candidates", 4)], []] and held.handled == [[("labels", 1)], [("clock", 2)]]
    bad = node._deliver(Sequenced(items=[("labels", 1), ("clock", 2)], groups=[5]))
    assert bad.split() == [[("candidates", 4)]] and node.counters["dropped.bad_groups"] == 1


def test_a_numbered_call_asked_again_is_answered_alike_and_nothing_is_handled_twice():
    bus, held = MemoryHub().bus(), Held({("labels", 1): [("candidates", 4)], ("labels", 9): [("candidates", 5)]})
    bus.handle_held, bus.published_since = held.handle_held, held.published_since
    node = Quiet(bus, ServiceSettings())

    def ask(item, stamp, call):
        return node._deliver(Sequenced(items=[item], header=Header(stamp=stamp), call=call)).split()

    assert ask(("labels", 1), 0.5, 1) == [[("candidates", 4)]]
    assert ask(("labels", 9), 0.5, 1) == [[("candidates", 4)]]  # a restarted simulator asks for its step again
    assert held.handled == [[("labels", 1)]] and node.counters["deliver.asked_again"] == 1
    assert ask(("labels", 9), 0.6, 1) == [[("candidates", 5)]]  # the next step's first call is new
    assert ask(("labels", 1), 0.0, 0) == ask(("labels", 1), 0.0, 0) == [[("candidates", 4)]]  # unnumbered: always handled
    assert len(held.handled) == 4
