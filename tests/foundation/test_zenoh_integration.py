"""Two real processes exchange every schema over Zenoh on 127.0.0.1 with multicast scouting off."""

import subprocess
from pathlib import Path

import pytest

from schemas.keys import TOPICS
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
