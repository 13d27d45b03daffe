"""Two real processes exchange every schema over Zenoh on 127.0.0.1 with multicast scouting off."""

import subprocess
import time
from pathlib import Path

import pytest

from schemas import Header, NavGoal, SimClock, Vector3, encode
from schemas.keys import CLOCK, NAV_GOAL, TOPICS
from sge.bus.session import ZenohBus
from sge.settings import ZenohSettings

from .conftest import PY, free_port
from .messages import example

PEER = Path(__file__).with_name("zenoh_peer.py")


@pytest.mark.integration
def test_every_schema_crosses_between_two_processes(spawn):
    port = free_port()
    settings = ZenohSettings(mode="peer", listen=[f"tcp/127.0.0.1:{port}"])
    assert settings.multicast_scouting is False
    bus = ZenohBus("robot", settings)
    received: dict[str, object] = {}
    try:
        for topic in TOPICS:
            bus.subscribe(topic, lambda msg, path=topic.path: received.setdefault(path, msg), service="child")
        bus.declare_alive("parent")
        child = spawn([PY, str(PEER), "--connect", f"tcp/127.0.0.1:{port}"], stderr=subprocess.PIPE, text=True)
        bus.spin(lambda: len(received) == len(TOPICS) or child.poll() is not None, max_seconds=40)
    finally:
        bus.close()
    assert child.wait(timeout=20) == 0, child.stderr.read()
    assert sorted(received) == sorted(t.path for t in TOPICS)
    for i, topic in enumerate(TOPICS):
        assert received[topic.path] == example(topic.model, salt=i), topic.path
    assert not any(k.startswith("dropped") for k in bus.counters)


@pytest.mark.integration
def test_a_holding_bus_handles_only_what_it_is_told_by_sequence_number():

    port = free_port()
    held = ZenohBus("robot", ZenohSettings(mode="peer", listen=[f"tcp/127.0.0.1:{port}"]))
    sender = ZenohBus("robot", ZenohSettings(mode="peer", connect=[f"tcp/127.0.0.1:{port}"]))
    got: list[float] = []
    try:
        held.hold()
        sender.hold()
        held.subscribe(CLOCK, lambda msg: got.append(msg.stamp))
        time.sleep(1.0)  # the subscription reaches the sender
        for stamp in (1.0, 2.0, 3.0):
            sender.publish(CLOCK, SimClock(header=Header(stamp=stamp)))
        numbers = [seq for _, seq in sender.published_since()]
        sender.session.put(CLOCK.key("robot"), encode(SimClock()))  # no sequence number: cannot be named
        held.spin(lambda: False, max_seconds=0.5)
        assert got == []  # nothing is handled until the simulator says
        held.handle_held([(CLOCK.path, numbers[1])], wait_s=5.0)
        assert got == [2.0] and held.counters[f"overwritten.{CLOCK.path}"] == 1  # the older one is dropped
        held.handle_held([(CLOCK.path, numbers[-1] + 6)], wait_s=0.2)  # never sent
        assert got == [2.0] and held.counters[f"dropped.never_arrived.{CLOCK.path}"] == 1
        assert held.counters[f"dropped.unsequenced.{CLOCK.path}"] == 1
    finally:
        held.close()
        sender.close()


@pytest.mark.integration
def test_a_restarted_holding_bus_gets_what_was_sent_before_it_subscribed_and_new_numbers_follow_old(router):
    peer = ZenohSettings(mode="peer", connect=[f"tcp/127.0.0.1:{router}"])  # as in sge run: through a router
    sender = ZenohBus("robot", peer)
    try:
        sender.hold()
        for goal_id in (1, 2, 3):  # sent while no one subscribes: a service that is down, say
            sender.publish(NAV_GOAL, NavGoal(goal_id=goal_id, position=Vector3()))
        sender.publish(CLOCK, SimClock(header=Header(stamp=7.0)))
        numbers = [seq for _, seq in sender.published_since()]
        for _ in range(5):  # each subscribes at once after opening, before it knows the router's routes
            late, got = ZenohBus("robot", peer), []
            late.hold()
            late.subscribe(CLOCK, lambda msg, got=got: got.append(msg.header.stamp))
            late.subscribe(NAV_GOAL, lambda msg, got=got: got.append(msg.goal_id))
            late.handle_held([(NAV_GOAL.path, n) for n in numbers[1:3]] + [(CLOCK.path, numbers[3])], wait_s=5.0)
            late.close()
            assert got == [2, 3, 7.0]  # from the publishers' caches
        successor = ZenohBus("robot", peer)
        successor.hold()
        successor.publish(NAV_GOAL, NavGoal(goal_id=4, position=Vector3()))
        assert successor.published_since()[0][1] > numbers[-1]
        successor.close()
    finally:
        sender.close()


@pytest.mark.integration
def test_a_raw_subscriber_gets_each_samples_publication_time(router):
    """Through a router, on this machine's wall clock: what the recorder writes as MCAP's publish time."""
    peer = ZenohSettings(mode="peer", connect=[f"tcp/127.0.0.1:{router}"])
    sender, listener = ZenohBus("robot", peer), ZenohBus("robot", peer)
    try:
        got = []
        listener.subscribe_raw(CLOCK.key("robot"), lambda key, payload, att, published: got.append(published))
        time.sleep(0.5)  # the subscription reaches the router
        before = time.time_ns()
        for stamp in (1.0, 2.0):
            sender.publish(CLOCK, SimClock(header=Header(stamp=stamp)))
        after = time.time_ns()
        listener.spin(lambda: len(got) == 2, max_seconds=5.0)
        assert len(got) == 2 and before <= got[0] < got[1] <= after
    finally:
        listener.close()
        sender.close()
