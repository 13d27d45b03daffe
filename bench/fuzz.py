"""``sge bench fuzz``: a mission that completes under a seeded flood of damaged messages on every key.

The mission runs twice as ``sge run --lockstep off`` (free-running, as on a robot; lock-stepped
services take only what the simulator hands them): once undisturbed, once while a fuzzer puts
``--per-key`` mutations (bench.mutations) of the mission's own messages on every key it saw and on each
service's configuration key, spread over ``--spread`` wall seconds from the clock's start. A table
(``<out>/fuzz.md``) compares the runs: processes that exited (the launcher's restarts), how the mission
ended, coverage, and each process's peak RSS against the undisturbed run's.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app.services import ROUTER, mission_services
from bench.faults import Mission, clock_started, latest_pids, log_lines, metrics_of, mission_args, restarts_of
from bench.mutations import mutate
from schemas import DecodeError, decode, encode
from schemas.keys import CLOCK, CONFIG, parse_key
from schemas.system import ConfigUpdate
from sge.bus.session import ZenohBus
from sge.settings import ZenohSettings

ENDPOINT = re.compile(r"the mission's bus is (tcp/\S+)")
QUIET_S, WARM_UP_MAX_S = 5.0, 120.0  # listen for real messages until no new key for QUIET_S (the clock running)
RSS_FACTOR = 1.5  # the bound on a process's peak RSS against the undisturbed run


@dataclass
class Run(Mission):
    peak_rss_kb: dict[str, int] = field(default_factory=dict)
    sent: dict[str, int] = field(default_factory=dict)  # key -> damaged messages put
    refused: dict[str, int] = field(default_factory=dict)  # key -> of those, what the codec refuses
    fuzz_s: float = 0.0


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge bench fuzz", description=__doc__.splitlines()[0])
    mission_args(p, budget=300.0, rtf=1.0)
    p.add_argument("--per-key", type=int, default=1000, help="damaged messages on each key")
    p.add_argument("--spread", type=float, default=60.0, help="wall seconds the flood takes")
    p.add_argument("--fuzz-seed", type=int, default=20240607)
    p.add_argument("--out", type=Path, default=Path("results/bench/fuzz"))
    return p.parse_args(argv)


def rss_kb(pid: int) -> int:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    return next((int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS:")), 0)


class Fuzzer(threading.Thread):
    """Listens to the mission until it hears no new key, then puts damaged copies of what it heard on each key."""

    def __init__(self, args: argparse.Namespace, endpoint: str, run: Run):
        super().__init__(name="fuzzer", daemon=True)
        self.args, self.result = args, run
        self.bus = ZenohBus("robot", ZenohSettings(mode="client", connect=[endpoint], listen=[], shared_memory=False))
        self.heard: dict[str, bytes] = {}

    def _on_sample(self, sample) -> None:
        key = str(sample.key_expr)
        if key not in self.heard and (parsed := parse_key(key)) is not None:
            payload = sample.payload.to_bytes()
            try:
                decode(payload, parsed[1].model)
            except DecodeError:
                return
            self.heard[key] = payload

    def run(self) -> None:
        listener = self.bus.session.declare_subscriber("sge/robot/**", self._on_sample)
        start = grown = time.monotonic()
        known = 0
        while time.monotonic() - start < WARM_UP_MAX_S:
            time.sleep(0.5)
            if len(self.heard) > known:
                known, grown = len(self.heard), time.monotonic()
            elif CLOCK.key("robot") in self.heard and time.monotonic() - grown >= QUIET_S:
                break
        listener.undeclare()
        valid = dict(self.heard)
        for service in mission_services("sge"):
            valid[CONFIG.key("robot", service)] = encode(ConfigUpdate(service=service, values={}))
        rng = np.random.default_rng(self.args.fuzz_seed)
        keys = sorted(valid)
        pause = self.args.spread / (self.args.per_key * len(keys))
        started = time.monotonic()
        for _ in range(self.args.per_key):
            for key in keys:
                others = [v for k, v in valid.items() if k != key]
                _, data = mutate(rng, valid[key], others)
                self._send(key, data)
                time.sleep(pause)
        self.result.fuzz_s = time.monotonic() - started

    def _send(self, key: str, data: bytes) -> None:
        self.bus.publish_raw(key, data, stream=parse_key(key)[1].stream)
        sent, refused = self.result.sent, self.result.refused
        sent[key] = sent.get(key, 0) + 1
        try:
            decode(data, parse_key(key)[1].model)
        except DecodeError:
            refused[key] = refused.get(key, 0) + 1


def sge_run(args: argparse.Namespace, results: Path) -> list[str]:
    return [sys.executable, "-m", "app.cli", "run", "--world", args.world, "--seed", str(args.seed),
            "--budget", str(args.budget), "--rtf", str(args.rtf), "--lockstep", "off", "--results", str(results)]


def run_mission(args: argparse.Namespace, run: Run, fuzz: bool) -> None:
    names = [ROUTER.name, *mission_services("sge")]
    (run.results / "services.log").unlink(missing_ok=True)
    err_path = run.results.parent / f"{run.label}.stderr"
    t0, fuzzer = time.monotonic(), None
    with open(err_path, "w") as err:
        proc = subprocess.Popen(sge_run(args, run.results), stdout=subprocess.DEVNULL, stderr=err)
        while proc.poll() is None:
            time.sleep(0.5)
            lines = log_lines(run.results)
            for name, pid in latest_pids(lines).items():
                run.peak_rss_kb[name] = max(run.peak_rss_kb.get(name, 0), rss_kb(pid))
            if fuzz and fuzzer is None and clock_started(lines, "off", names):
                endpoint = ENDPOINT.search(err_path.read_text())
                fuzzer = Fuzzer(args, endpoint[1], run)
                fuzzer.start()
    if fuzzer is not None:
        fuzzer.join(timeout=args.spread * 2 + 60)
        fuzzer.bus.close()
    run.rc, run.wall_s = proc.returncode, time.monotonic() - t0


def outcome(run: Run) -> tuple[dict, dict[str, int]]:
    return metrics_of(run.results), restarts_of(log_lines(run.results))


def table(args: argparse.Namespace, clean: Run, fuzzed: Run) -> str:
    out = [f"# sge bench fuzz: {args.world} seed {args.seed}, budget {args.budget:.0f} s sim, rtf {args.rtf:g}, "
           "--lockstep off", ""]
    out += ["| run | rc | end | sim s | wall s | coverage % | exits (restarts) | damaged messages sent |",
            "|---|---|---|---|---|---|---|---|"]
    for run in (clean, fuzzed):
        m, restarts = outcome(run)
        exits = ", ".join(f"{n} {c}" for n, c in restarts.items()) or "0"
        sent = f"{sum(run.sent.values())} on {len(run.sent)} keys in {run.fuzz_s:.0f} s" if run.sent else "none"
        out.append(f"| {run.label} | {run.rc} | {m.get('end', 'no metrics.json')} | {m.get('sim_time', 0):.1f} | "
                   f"{run.wall_s:.0f} | {m.get('coverage', float('nan')):.2f} | {exits} | {sent} |")
    out += ["", "| process | peak RSS undisturbed (MB) | peak RSS fuzzed (MB) | ratio |", "|---|---|---|---|"]
    for name in sorted(clean.peak_rss_kb):
        a, b = clean.peak_rss_kb[name], fuzzed.peak_rss_kb.get(name, 0)
        out.append(f"| {name} | {a / 1024:.0f} | {b / 1024:.0f} | {b / a:.2f} |" if a else f"| {name} | — | — | — |")
    out += ["", "| key | sent | refused by the codec |", "|---|---|---|"]
    out += [f"| {key} | {n} | {fuzzed.refused.get(key, 0)} |" for key, n in sorted(fuzzed.sent.items())]
    return "\n".join(out) + "\n"


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    clean, fuzzed = Run("clean", args.out / "clean"), Run("fuzzed", args.out / "fuzzed")
    for run, fuzz in ((clean, False), (fuzzed, True)):
        print(f"sge bench fuzz: {run.label} run in {run.results}", file=sys.stderr, flush=True)
        run_mission(args, run, fuzz)
    text = table(args, clean, fuzzed)
    (args.out / "fuzz.md").write_text(text)
    print(text)
    _, restarts = outcome(fuzzed)
    worst = max((fuzzed.peak_rss_kb.get(n, 0) / a for n, a in clean.peak_rss_kb.items() if a), default=0.0)
    return 0 if fuzzed.rc == 0 and not restarts and worst <= RSS_FACTOR else 1
