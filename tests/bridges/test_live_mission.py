"""``sge run --record --viz``: a Foxglove WebSocket client (@foxglove/ws-protocol, from npm) watches a
short mission and receives every channel the live view advertises; the recording opens in @mcap/core."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from services.recorder.mcap_file import SGE_ENCODING
from tests.bridges.conftest import read_with_mcap_core
from tests.bridges.test_recorder import FOXGLOVE_CORE
from tests.foundation.conftest import free_port


@pytest.mark.system
def test_a_foxglove_client_receives_every_advertised_channel_and_the_recording_reads(tmp_path: Path, node_clients):
    port, results = free_port(), tmp_path / "mission"
    mission = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "run", "--world", "box", "--budget", "40", "--profile", "fast",
         "--record", "--viz", str(port), "--results", str(results)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        # started with the mission: it waits for the live view's port, then for the core channels
        watch = subprocess.run(["node", str(node_clients / "ws_watch.mjs"), f"ws://127.0.0.1:{port}", "90",
                                ",".join(sorted(FOXGLOVE_CORE)), "--wait"], capture_output=True, text=True,
                               timeout=150)
        _, err = mission.communicate(timeout=300)
    finally:
        if mission.poll() is None:
            mission.kill()
    assert mission.returncode == 0, err[-3000:]
    assert watch.returncode == 0, watch.stdout[-2000:] + watch.stderr[-2000:]
    seen = json.loads(watch.stdout)
    advertised = {c["topic"] for c in seen["channels"]}
    assert FOXGLOVE_CORE <= advertised
    assert all(seen["counts"].get(topic, 0) > 0 for topic in advertised), seen["counts"]
    assert all(c["schemaName"].startswith("foxglove.") for c in seen["channels"])

    recording = read_with_mcap_core(node_clients, results / "recording.mcap")
    assert recording["complete"]
    keys = {c["topic"] for c in recording["channels"] if c["messageEncoding"] == SGE_ENCODING}
    assert {"sge/robot/camera/rgb", "sge/robot/planner/plan", "sge/robot/nav/goal"} <= keys
    assert recording["counts"]["sge/robot/sim/clock"] > 0
