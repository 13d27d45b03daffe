"""A large RGB + depth pair crosses two real processes over Zenoh, through shared memory and without it."""

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from schemas import DepthImage, RgbImage
from schemas.codec import encode, encode_into
from schemas.keys import DEPTH, RGB
from sge.bus.session import ZenohBus
from sge.settings import ZenohSettings

from .conftest import PY, free_port
from .zenoh_shm_peer import large_pair

PEER = Path(__file__).with_name("zenoh_shm_peer.py")


def test_encode_into_writes_the_bytes_of_encode():
    for msg in large_pair():
        assert bytes(encode_into(msg, bytearray)) == encode(msg)


def test_small_messages_and_no_shm_use_plain_buffers():
    bus = ZenohBus("robot", ZenohSettings(shared_memory=False))
    try:
        assert isinstance(bus._buffer(1 << 20), bytearray)
        assert bus.counters["shm.published"] == 0
    finally:
        bus.close()


@pytest.mark.integration
@pytest.mark.parametrize("shared_memory", [True, False], ids=["shm", "no-shm"])
def test_large_images_cross_two_processes(spawn, shared_memory):
    port = free_port()
    bus = ZenohBus("robot", ZenohSettings(listen=[f"tcp/127.0.0.1:{port}"], shared_memory=shared_memory))
    received: dict[str, object] = {}
    try:
        bus.subscribe(RGB, lambda m: received.setdefault("rgb", m), service="child")
        bus.subscribe(DEPTH, lambda m: received.setdefault("depth", m), service="child")
        bus.declare_alive("parent")
        argv = [PY, str(PEER), "--connect", f"tcp/127.0.0.1:{port}"] + ([] if shared_memory else ["--no-shm"])
        child = spawn(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        bus.spin(lambda: len(received) == 2 or child.poll() is not None, max_seconds=40)
    finally:
        bus.close()
    assert child.wait(timeout=20) == 0, child.stderr.read()
    counters = json.loads(child.stdout.read().strip().splitlines()[-1])
    rgb, depth = large_pair()
    assert isinstance(received["rgb"], RgbImage) and isinstance(received["depth"], DepthImage)
    assert received["rgb"].header == rgb.header
    np.testing.assert_array_equal(received["rgb"].data, rgb.data)
    np.testing.assert_array_equal(received["depth"].data, depth.data)  # NaNs compare equal here
    assert counters.get("shm.alloc_failed", 0) == 0
    assert (counters.get("shm.published", 0) > 0) == shared_memory
