"""The whole stack, free-running over Zenoh on 127.0.0.1, under a seeded flood of damaged messages on every
key a service takes: no service dies, each counts the undecodable ones, none grows without bound, and
candidates or plans keep coming afterwards."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from app import launch_config as topo
from app.mission.cli import free_port, write_configs
from app.mission.config import MissionConfig
from app.services import mission_services
from bench.mutations import mutate
from schemas import DecodeError, Diagnostics, decode, encode
from schemas.keys import CANDIDATES, DIAGNOSTICS, PLAN, TOPICS, Stream
from sge.bus.session import ZenohBus
from sge.settings import ZenohSettings
from tests.foundation.messages import example

pytestmark = pytest.mark.system

ROBOT, SEED, PER_KEY = "robot", 20240607, 1000
BURST, PAUSE_S = 26, 0.004  # puts between pauses: about 10 s for 26 keys x 1000
DIAGNOSTICS_S = 0.5
RSS_FACTOR, RSS_SLACK_KB = 1.5, 50 * 1024
# Sent on each sensor key after the flood: the sample its ring keeps, so a busy service that decoded
# none of the damaged ones before they were overwritten still meets an undecodable one. It is sent with
# congestion control BLOCK: a queue still full of the flood must not drop it.
LAST, LAST_PAUSE_S = b"\xff not an SGE message", 1.0
LAST_QOS = dict(congestion_control=zenoh.CongestionControl.BLOCK, priority=zenoh.Priority.DATA)
BY_PATH = {t.path: t for t in TOPICS}
# What real publishers use (sge.bus.session): sensor samples may be dropped, control ones never.
QOS = {
    Stream.SENSOR: dict(congestion_control=zenoh.CongestionControl.DROP, priority=zenoh.Priority.DATA),
    Stream.CONTROL: dict(congestion_control=zenoh.CongestionControl.BLOCK, priority=zenoh.Priority.INTERACTIVE_HIGH,
                         express=True),
}


def start_stack(tmp_path: Path, endpoint: str) -> dict[str, subprocess.Popen]:
    """The router, then every service of an SGE mission in the box world, each its own process."""
    names = list(mission_services("sge"))
    mission = MissionConfig(world="box", lockstep="off", profile="fast", real_time_factor=1.0, budget_s=3600,
                            results_dir=tmp_path / "mission",
                            overrides={n: {"diagnostics_period_s": DIAGNOSTICS_S} for n in names})
    write_configs(mission, tmp_path / "config", endpoint)
    procs = {}
    for spec in topo.topology(names, tmp_path / "config", topo.REPO / topo.NATIVE_ZENOH_DIR, endpoint):
        log = open(tmp_path / f"{spec.name}.log", "w")
        procs[spec.name] = subprocess.Popen(list(spec.argv), env={**os.environ, **spec.env}, cwd=topo.REPO,
                                            stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        if spec.ready_port:
            wait_for(lambda port=spec.ready_port: port_open(port), 20, "the router to listen")
    return procs


def stop_stack(procs: dict[str, subprocess.Popen]) -> None:
    for p in reversed(list(procs.values())):
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
    for p in procs.values():
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)


def port_open(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def wait_for(condition, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.2)


def rss_kb(pid: int) -> int:
    line = next(x for x in Path(f"/proc/{pid}/status").read_text().splitlines() if x.startswith("VmRSS:"))
    return int(line.split()[1])


class Watch:
    """The newest diagnostics of each service, and when candidates or plans last arrived."""

    def __init__(self, session: zenoh.Session):
        self.lock = threading.Lock()
        self.diagnostics: dict[str, Diagnostics] = {}
        self.outputs: list[float] = []
        self.subscribers = [session.declare_subscriber(DIAGNOSTICS.key(ROBOT), self._on_diagnostics)] + [
            session.declare_subscriber(t.key(ROBOT), lambda s, t=t: self._on_output(s, t)) for t in (CANDIDATES, PLAN)]

    def _on_diagnostics(self, sample: zenoh.Sample) -> None:
        msg = decode(sample.payload.to_bytes(), Diagnostics)
        with self.lock:
            self.diagnostics[msg.service] = msg

    def _on_output(self, sample: zenoh.Sample, topic) -> None:
        try:
            decode(sample.payload.to_bytes(), topic.model)
        except DecodeError:
            return
        with self.lock:
            self.outputs.append(time.monotonic())

    def counters(self) -> dict[str, dict[str, int]]:
        with self.lock:
            return {name: dict(d.counters) for name, d in self.diagnostics.items()}


def subscriptions(counters: dict[str, dict[str, int]]) -> dict[str, list[str]]:
    """Each service's subscribed topic paths, as its own counters list them (``received.<path>``, zero from
    the start)."""
    return {name: sorted(k.removeprefix("received.") for k in c if k.startswith("received.") and
                         k.removeprefix("received.") in BY_PATH) for name, c in counters.items()}


def payloads(keys: list[tuple[str, str]]) -> dict[str, tuple[list[str], list[bytes], int]]:
    """Per key: the mutations' names, the payloads, and how many of them ``decode`` rejects."""
    rng = np.random.default_rng(SEED)
    valid = {t.path: encode(example(t.model)) for t in TOPICS}
    out = {}
    for key, path in keys:
        others = [v for p, v in valid.items() if p != path]
        names, datas, rejected = [], [], 0
        for _ in range(PER_KEY):
            name, data = mutate(rng, valid[path], others)
            try:
                decode(data, BY_PATH[path].model)
            except DecodeError:
                rejected += 1
            names.append(name)
            datas.append(data)
        out[key] = (names, datas, rejected)
    return out


def expected_drops(subs, keys_of, plan) -> dict[tuple[str, str], tuple[Stream, int]]:
    """Undecodable messages sent per (service, path); a sensor key also gets the undecodable ``LAST``."""
    return {(name, path): (BY_PATH[path].stream, plan[keys_of[name, path]][2] + (BY_PATH[path].stream is Stream.SENSOR))
            for name, paths in subs.items() for path in paths}


def assert_alive(procs: dict[str, subprocess.Popen], tmp_path: Path, last: dict[str, tuple[str, str]]) -> None:
    dead = {n: p.returncode for n, p in procs.items() if p.poll() is not None}
    assert not dead, f"exited {dead}; last mutations per key {last}:\n" + "\n".join(
        f"--- {n}.log ---\n{(tmp_path / f'{n}.log').read_text()[-4000:]}" for n in dead)


@pytest.mark.timeout(150)
def test_every_service_survives_a_seeded_flood_of_damaged_messages_on_every_key_it_takes(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    procs: dict[str, subprocess.Popen] = {}
    bus = None
    try:
        procs = start_stack(tmp_path, endpoint)
        services = [n for n in procs if n != "router"]
        bus = ZenohBus(ROBOT, ZenohSettings(mode="client", connect=[endpoint], shared_memory=False))
        watch = Watch(bus.session)
        wait_for(lambda: (assert_alive(procs, tmp_path, {}), set(services) <= bus.alive(timeout=1.0))[1], 90,
                 "every service's liveliness token")
        wait_for(lambda: set(services) <= set(watch.counters()), 20, "every service's diagnostics")
        subs = subscriptions(watch.counters())
        for name, paths in subs.items():
            assert {"config", "sim/clock"} <= set(paths), (name, paths)

        # every key some service takes; a per-service key (config) once per service
        keys_of = {(n, p): BY_PATH[p].key(ROBOT, n) for n, paths in subs.items() for p in paths}
        keys = sorted({(k, p) for (_, p), k in keys_of.items()})
        plan = payloads(keys)
        expected = expected_drops(subs, keys_of, plan)
        before = watch.counters()
        rss_before = {n: rss_kb(procs[n].pid) for n in services}
        publishers = {k: bus.session.declare_publisher(k, **QOS[BY_PATH[p].stream]) for k, p in keys}

        started, last = time.monotonic(), {}
        for i in range(PER_KEY):
            for j, (key, _) in enumerate(keys):
                names, datas, _ = plan[key]
                publishers[key].put(datas[i])
                last[key] = (i, names[i])
                if (i * len(keys) + j) % BURST == BURST - 1:
                    time.sleep(PAUSE_S)
            if i % 50 == 0:
                assert_alive(procs, tmp_path, last)
        time.sleep(LAST_PAUSE_S)
        for key, path in keys:
            if BY_PATH[path].stream is Stream.SENSOR:
                bus.session.put(key, LAST, **LAST_QOS)
        fuzz_s = time.monotonic() - started

        def drops(counters, name, path):
            return counters.get(name, {}).get(f"dropped.decode.{path}", 0) - before[name].get(f"dropped.decode.{path}", 0)

        def settled() -> bool:
            assert_alive(procs, tmp_path, last)
            now = watch.counters()
            return all(drops(now, n, p) == want if s is Stream.CONTROL else drops(now, n, p) > 0
                       for (n, p), (s, want) in expected.items())

        try:
            wait_for(settled, 30, "the services to count every undecodable message")
        except AssertionError:
            pass  # the assertions below say which counter is short
        after = watch.counters()
        rss_after = {n: rss_kb(procs[n].pid) for n in services}
        report = {f"{n} {p}": (drops(after, n, p), want) for (n, p), (_, want) in expected.items()}
        print(f"fuzzed {len(keys)} keys x {PER_KEY} in {fuzz_s:.1f} s; (counted, undecodable sent): {report}; "
              f"RSS kB before {rss_before} after {rss_after}")
        for (name, path), (stream, want) in expected.items():
            got = drops(after, name, path)
            if stream is Stream.CONTROL:
                # control keys: reliable, congestion control BLOCK, a FIFO in the service: every one arrives
                assert got == want, f"{name} counted {got} undecodable on {path}, {want} were sent"
            else:
                # sensor keys keep only the latest sample (a ring of one; older ones are counted as
                # overwritten, never decoded) and are published with congestion control DROP: only some
                # of the damaged ones are ever decoded, and no valid message counts as undecodable
                assert 0 < got <= want, f"{name} counted {got} undecodable on {path}, {want} were sent"
        for name in services:
            assert rss_after[name] <= RSS_FACTOR * rss_before[name] + RSS_SLACK_KB, (name, rss_before, rss_after)

        fuzz_end = time.monotonic()
        wait_for(lambda: (assert_alive(procs, tmp_path, last), any(t > fuzz_end for t in watch.outputs))[1], 30,
                 "candidates or plans after the fuzzing")
        assert_alive(procs, tmp_path, last)
    finally:
        if bus is not None:
            bus.close()
        stop_stack(procs)
    codes = {n: p.returncode for n, p in procs.items()}
    print(f"exit codes after SIGTERM: {codes}")
    assert None not in codes.values(), codes
