"""What every node shares: the counted, throttled log of a repeated event, and the stop flag."""

import logging
import os
import signal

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
