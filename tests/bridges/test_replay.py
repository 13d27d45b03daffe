"""Reading a recording back and replaying it over Zenoh; damaged files give a line naming the file, the
channel and the byte offset, and the rest is read; the file is never changed."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader

from app.bridges.recording import Recorded, Report, read_recording
from app.bridges.replay import in_sent_order
from app.mission.cli import write_configs
from schemas import Header, MissionProgress, NavGoal, SimClock, encode
from schemas.geometry import Vector3
from schemas.keys import PROGRESS, Stream, parse_key
from services.recorder.core import Recorder
from services.recorder.mcap_file import McapFile
from sge.bus.session import ZenohBus
from sge.settings import ZenohSettings
from tests.bridges.conftest import RECORDED, read_with_mcap_core
from tests.foundation.conftest import free_port


def sge_messages(path: Path) -> int:
    with open(path, "rb") as f:
        return sum(1 for _, c, _ in make_reader(f).iter_messages() if c.message_encoding == "sge")


def test_a_whole_recording_reads_back_message_for_message(recorded):
    path, published = recorded
    report = Report()
    keys = Counter(r.key for r in read_recording(path, report))
    assert keys == published and not report.counts


def test_a_truncated_recording_is_read_up_to_its_last_complete_record(recorded, tmp_path):
    path, _ = recorded
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(path.read_bytes()[: int(path.stat().st_size * 0.6)])
    report = Report()
    read = list(read_recording(cut, report))
    assert 0 < len(read) < sge_messages(path)
    assert report.counts["truncated"] == 1
    assert str(cut) in report.problems[0] and "readable up to byte" in report.problems[0]


def test_a_damaged_chunk_is_skipped_and_the_chunks_after_it_are_read(recorded, tmp_path):
    path, _ = recorded
    data = bytearray(path.read_bytes())
    with open(path, "rb") as f:
        chunks = make_reader(f).get_summary().chunk_indexes
    victim = chunks[len(chunks) // 2]
    middle = victim.chunk_start_offset + victim.chunk_length // 2
    data[middle: middle + 64] = bytes(64)  # inside the compressed records: framing intact, contents not
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    report = Report()
    read = list(read_recording(damaged, report))
    assert report.counts["bad_chunk"] == 1 and not report.counts["truncated"]
    assert f"byte ~{victim.chunk_start_offset}" in report.problems[0]
    assert sge_messages(path) - 2000 < len(read) < sge_messages(path)  # one chunk's worth lost, no more


def test_a_sensor_stream_that_falls_silent_is_reported_as_a_gap_and_the_rest_is_read(tmp_path):
    path = tmp_path / "gap.mcap"
    clock = [(i / 10, "sge/robot/sim/clock", encode(SimClock(header=Header(stamp=i / 10)))) for i in range(50)]
    clock += [(8.0 + i / 10, "sge/robot/sim/clock", encode(SimClock(header=Header(stamp=8.0 + i / 10)))) for i in range(20)]
    goal = NavGoal(header=Header(stamp=0.5), goal_id=1, position=Vector3(x=1.0, y=0.0, z=0.0))
    goals = [(t, "sge/robot/nav/goal", encode(goal)) for t in (0.55, 7.55)]  # event-driven: 7 s apart is no gap
    file = McapFile(path)
    recorder = Recorder(file, None, foxglove=False, view_rate_hz=1.0, count=lambda *a: None)
    for t, key, payload in sorted(clock + goals):
        recorder.add(key, payload, log_time_ns=round(t * 1e9))
    file.close()
    report = Report()
    assert len(list(read_recording(path, report))) == 72
    assert report.counts == {"gap": 1}
    [line] = report.problems
    assert f"{path}: channel sge/robot/sim/clock: nothing for 3.1 s (it came every 0.10 s) from 4.9 s" in line
    assert "byte ~" in line


def test_replay_republishes_the_recording_over_zenoh(recorded, tmp_path):
    path, published = recorded
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    port = free_port()
    bus = ZenohBus("robot", ZenohSettings(mode="peer", listen=[f"tcp/127.0.0.1:{port}"], connect=[]))
    got: Counter = Counter()
    bus.subscribe_raw("sge/robot/**", lambda key, *_: got.update([key]))
    try:
        run = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(path), "--rate", "20",
                              "--skip", "diagnostics/*", "--connect", f"tcp/127.0.0.1:{port}"],
                             capture_output=True, text=True, timeout=120)
        bus.spin(lambda: False, max_seconds=1.0)
    finally:
        bus.close()
    assert run.returncode == 0, run.stderr[-2000:]
    assert "0 unreadable" in run.stderr
    expected = Counter({k: n for k, n in published.items() if not k.startswith("sge/robot/diagnostics/")})
    control = {k for k in expected if parse_key(k)[1].stream is Stream.CONTROL}
    assert {k: got[k] for k in control} == {k: expected[k] for k in control}
    assert set(got) == set(expected)  # sensor streams may drop under congestion (DROP): present, not counted
    assert hashlib.sha256(path.read_bytes()).hexdigest() == before


@pytest.mark.integration
def test_a_lock_stepped_replay_drives_the_services_to_what_they_did_live(recorded, tmp_path):
    """The sampler, validator and planner rerun on the recording, each in its own process, keeping step."""
    path, _ = recorded
    write_configs(RECORDED, tmp_path / "config", "tcp/127.0.0.1:7447")  # the recorded mission's values
    run = subprocess.run([sys.executable, "-m", "app.cli", "bench", "replay", str(path), "--rate", "50",
                          "--configs", str(tmp_path / "config"), "--out", str(tmp_path / "bench")],
                         capture_output=True, text=True, timeout=240)
    assert run.returncode == 0, run.stderr[-3000:]
    counts = json.loads((tmp_path / "bench" / "replay.json").read_text())
    assert counts["live"]["sampler/candidates"] > 0 and counts["live"]["planner/plan"] > 0
    assert counts["replayed"] == counts["live"], run.stderr[-3000:]
    assert "0 messages unanswered" in run.stderr


def test_replay_names_the_services_it_cannot_keep_step_with(recorded):
    path, _ = recorded
    run = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(path), "--lockstep", "sampler,plannr"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2 and "no service plannr" in run.stderr, run.stderr


def test_replay_of_what_is_not_a_recording_says_so(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x89MCAP0\r\n" + b"\xff" * 100)
    missing = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(tmp_path / "none.mcap")],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and "no such file" in missing.stderr
    port = free_port()
    run = subprocess.run([sys.executable, "-m", "app.cli", "replay", str(junk), "--fast",
                          "--connect", f"tcp/127.0.0.1:{port}"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 1, run.stderr[-2000:]  # nothing replayed
    assert str(junk) in run.stderr and "truncated 1" in run.stderr
    assert junk.read_bytes() == b"\x89MCAP0\r\n" + b"\xff" * 100


@pytest.mark.integration
def test_a_recorder_killed_with_sigkill_leaves_a_file_readable_to_its_last_chunk(tmp_path, node_clients):
    port = free_port()
    out = tmp_path / "killed.mcap"
    bus = ZenohBus("robot", ZenohSettings(mode="peer", listen=[f"tcp/127.0.0.1:{port}"], connect=[]))
    env = {"SGE_RECORDER_OUTPUT": str(out), "SGE_RECORDER_FLUSH_PERIOD_S": "0.5",
           "SGE_RECORDER_ZENOH__CONNECT": f'["tcp/127.0.0.1:{port}"]', "SGE_RECORDER_ZENOH__LISTEN": "[]"}
    recorder = subprocess.Popen([sys.executable, "-m", "services.recorder"], env={**os.environ, **env},
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        _wait_alive(bus, "recorder")
        sent = _publish_progress(bus, seconds=3.0)
        time.sleep(1.5)  # three flush periods: everything sent is in complete chunks
        recorder.kill()
        recorder.wait(timeout=10)
    finally:
        bus.close()
        if recorder.poll() is None:
            recorder.kill()
    report = Report()
    read = [r for r in read_recording(out, report) if r.topic.path == "supervisor/progress"]
    assert len(read) == sent  # every message flushed before the kill, and no footer: no summary
    seen = read_with_mcap_core(node_clients, out)
    assert not seen["complete"] and seen["counts"]["sge/robot/supervisor/progress"] == sent


def _wait_alive(bus: ZenohBus, service: str, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while service not in bus.alive(timeout=0.5):
        assert time.monotonic() < end, f"{service} did not come up"


def _publish_progress(bus: ZenohBus, seconds: float) -> int:
    n, end = 0, time.monotonic() + seconds
    while time.monotonic() < end:
        n += 1
        bus.publish(PROGRESS, MissionProgress(header=Header(stamp=float(n), seq=n), waypoints=n))
        time.sleep(0.01)
    return n



def test_a_recording_replays_in_the_order_its_messages_were_sent():
    """A clock received before the image sent ahead of it (Zenoh's priorities) is replayed after it."""
    def rec(name: str, sent_ms: int, received_ms: int) -> Recorded:
        return Recorded(received_ms * 1_000_000, sent_ms * 1_000_000, name, None, None, None)

    received = [rec("clock 1", 10, 11), rec("image 1", 5, 40), rec("odom 1", 30, 41), rec("clock 2", 110, 111),
                rec("same time a", 2000, 2001), rec("same time b", 2000, 2002), rec("late", 200, 2600)]
    order = [r.key for r in in_sent_order(iter(received), window_s=1.0)]
    # by send time, ties in file order; one received past the window goes before what still waits, not
    # before what was let go already
    assert order == ["image 1", "clock 1", "odom 1", "clock 2", "late", "same time a", "same time b"]
