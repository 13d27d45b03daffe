"""``sge bench faults``: a mission survives ``kill -9`` of each of its processes.

The mission runs twice as ``sge run`` child processes: once undisturbed, once with every service and
the router sent SIGKILL in turn at evenly spaced wall times. The launcher restarts each; the simulator,
planner and supervisor resume from the mission's state folder. A table compares the runs
(``<out>/faults.md``).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from app.services import ROUTER, mission_services

# exact survives a kill: a call to a dead service comes back at once unanswered, and the step waits
# for it to be back and hands it the same messages again (from the publishers' caches).
DEFAULT_LOCKSTEP = "exact"
STARTED = re.compile(r"^\[launch\] started (\S+) \(pid (\d+)\)")
CRASHED = re.compile(r"^\[launch\] (\S+) crashed")
NO_ANSWER = re.compile(r"'lockstep\.no_answer\.(\w+)': (\d+)")
NEVER_ARRIVED = re.compile(r"'dropped\.never_arrived\.[^']+': (\d+)")
STOPPED = re.compile(r"^\[(\w+)\] .* stopped after .*counters")
RESTORED = {"sim_bridge": re.compile(r"^\[sim_bridge\] .*(resumed at t=\S+ s \(step \d+\))"),
            "planner": re.compile(r"^\[planner\] .*restored (\d+) waypoints"),
            "supervisor": re.compile(r"^\[supervisor\] .*(resumed mission.*)$")}


@dataclass
class Kill:
    name: str
    pid: int
    at_s: float  # wall seconds after the clock started
    back_after_s: float | None = None  # wall seconds until the launcher had started it again


@dataclass
class Mission:
    """One ``sge run`` of a benchmark: where its results are, its exit status and wall time."""

    label: str
    results: Path
    rc: int = 0
    wall_s: float = 0.0


@dataclass
class Run(Mission):
    active_s: float = 0.0  # wall seconds from the clock's start to the end
    kills: list[Kill] = field(default_factory=list)
    missed: list[str] = field(default_factory=list)  # not running when its turn came, or the mission had ended


def mission_args(p: argparse.ArgumentParser, budget: float, rtf: float) -> None:
    """The arguments of the mission a benchmark runs with ``sge run``."""
    p.add_argument("--world", default="box")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget", type=float, default=budget, help="sim seconds")
    p.add_argument("--rtf", type=float, default=rtf)


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge bench faults", description=__doc__.splitlines()[0])
    mission_args(p, budget=240.0, rtf=4.0)
    p.add_argument("--lockstep", choices=["exact", "settle", "off"], default=DEFAULT_LOCKSTEP)
    p.add_argument("--out", type=Path, default=Path("results/bench/faults"))
    p.add_argument("--only", help="comma-separated processes to kill (default: every one)")
    return p.parse_args(argv)


def sge_run(args: argparse.Namespace, results: Path) -> list[str]:
    return [sys.executable, "-m", "app.cli", "run", "--world", args.world, "--seed", str(args.seed),
            "--budget", str(args.budget), "--rtf", str(args.rtf), "--lockstep", args.lockstep,
            "--results", str(results)]


def log_lines(results: Path) -> list[str]:
    try:
        return (results / "services.log").read_text(errors="replace").splitlines()
    except FileNotFoundError:
        return []


def latest_pids(lines: list[str]) -> dict[str, int]:
    return {m[1]: int(m[2]) for m in map(STARTED.match, lines) if m}


def clock_started(lines: list[str], lockstep: str, names: list[str]) -> bool:
    """Lock-stepped: the simulator said its clock starts; free-running: every process was started."""
    if lockstep != "off":
        return any(line.startswith("[sim_bridge]") and "clock starts" in line for line in lines)
    return set(names) <= latest_pids(lines).keys()


def is_process(pid: int, name: str, results: Path) -> bool:
    """The pid is still the process the launcher started (not reused): its command line names its config."""
    try:
        cmdline = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return False
    mark = "sge.router" if name == ROUTER.name else str(results / "config" / f"{name}.yaml")
    return mark in cmdline


def run_mission(args: argparse.Namespace, run: Run, targets: list[str], span_s: float) -> None:
    """One ``sge run``; with targets, each is SIGKILLed in turn at i/(n+1) of ``span_s`` after the clock starts."""
    names = [ROUTER.name, *mission_services("sge")]
    for stale in ("services.log", "metrics.json"):  # a previous run's: its clock line and pids would mislead
        (run.results / stale).unlink(missing_ok=True)
    t0, clock_at = time.monotonic(), None
    with open(run.results.parent / f"{run.label}.stderr", "w") as err:
        proc = subprocess.Popen(sge_run(args, run.results), stdout=subprocess.DEVNULL, stderr=err)
        pending = list(targets)
        while proc.poll() is None:
            time.sleep(0.2)
            now = time.monotonic()
            if clock_at is None:
                if clock_started(log_lines(run.results), args.lockstep, names):
                    clock_at = now
                continue
            if pending and now - clock_at >= span_s * (len(targets) - len(pending) + 1) / (len(targets) + 1):
                kill(run, pending.pop(0), now - clock_at)
            if any(k.back_after_s is None for k in run.kills):
                note_restarts(run, log_lines(run.results), now - clock_at)
        run.missed += pending
    run.rc, run.wall_s = proc.returncode, time.monotonic() - t0
    run.active_s = run.wall_s - ((clock_at - t0) if clock_at else 0.0)


def kill(run: Run, name: str, at_s: float) -> None:
    pid = latest_pids(log_lines(run.results)).get(name)
    if pid is None or not is_process(pid, name, run.results):
        run.missed.append(name)
        return
    os.kill(pid, signal.SIGKILL)
    run.kills.append(Kill(name, pid, at_s))
    print(f"sge bench faults: t+{at_s:.0f} s: SIGKILL {name} (pid {pid})", file=sys.stderr, flush=True)


def note_restarts(run: Run, lines: list[str], now_s: float) -> None:
    pids = latest_pids(lines)
    for k in run.kills:
        if k.back_after_s is None and pids.get(k.name, k.pid) != k.pid:
            k.back_after_s = now_s - k.at_s


def metrics_of(results: Path) -> dict:
    """A run's metrics.json, empty when it wrote none."""
    try:
        return json.loads((results / "metrics.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return {}


def restarts_of(lines: list[str]) -> dict[str, int]:
    """How often the launcher restarted each process (crashed, or killed)."""
    restarts: dict[str, int] = {}
    for match in filter(None, map(CRASHED.match, lines)):
        restarts[match[1]] = restarts.get(match[1], 0) + 1
    return restarts


def outcome(run: Run) -> dict:
    """What the table shows of one run: its metrics.json and what its services' log says."""
    lines = log_lines(run.results)
    m, restarts = metrics_of(run.results), restarts_of(lines)
    stopped = [line for line in lines if line.startswith("[sim_bridge]") and "stopped after" in line]
    no_answer = dict(NO_ANSWER.findall(stopped[-1])) if stopped else {}
    waited: dict[str, int] = {}
    for line in lines:
        if (match := STOPPED.match(line)) and (n := sum(map(int, NEVER_ARRIVED.findall(line)))):
            waited[match[1]] = waited.get(match[1], 0) + n
    restored = {}
    for name, pattern in RESTORED.items():
        found = [mt for mt in map(pattern.match, lines) if mt]
        killed = any(k.name == name for k in run.kills)
        restored[name] = (f"yes ({found[-1][1]} waypoints)" if name == "planner" else f"yes ({found[-1][1]})") \
            if found else ("NO" if killed else "not killed")
    return {"coverage": m.get("coverage"), "explored_volume": m.get("explored_volume"),
            "taboo": m.get("taboo_regions_total"), "failed": m.get("failed"), "visited": m.get("visited"),
            "sim_time": m.get("sim_time"), "end": m.get("end", "no metrics.json"), "rc": run.rc,
            "wall_s": run.wall_s, "restarts": restarts, "no_answer": no_answer, "waited": waited, "restored": restored}


def _num(value, fmt: str) -> str:
    return "—" if value is None else format(value, fmt)


def table(args: argparse.Namespace, runs: list[Run]) -> str:
    rows = [(r.label, outcome(r)) for r in runs]
    head = ["run", "rc", "end", "sim s", "wall s", "coverage %", "explored m³", "taboo", "visited", "failed goals",
            "restarts seen", "unanswered calls", "messages waited for in vain", "simulator resumed", "planner restored",
            "supervisor resumed"]
    out = [f"# sge bench faults: {args.world} seed {args.seed}, budget {args.budget:.0f} s sim, rtf {args.rtf:g}, "
           f"--lockstep {args.lockstep}", "",
           "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for label, o in rows:
        restarts = ", ".join(f"{n} {c}" for n, c in o["restarts"].items()) or "none"
        missed = ", ".join(f"{n} {c}" for n, c in o["no_answer"].items()) or "none"
        waited = ", ".join(f"{n} {c}" for n, c in o["waited"].items()) or "none"
        out.append("| " + " | ".join([label, str(o["rc"]), o["end"], _num(o["sim_time"], ".1f"), _num(o["wall_s"], ".0f"),
                                      _num(o["coverage"], ".2f"), _num(o["explored_volume"], ".1f"), _num(o["taboo"], "d"),
                                      _num(o["visited"], "d"), _num(o["failed"], "d"), restarts, missed, waited,
                                      o["restored"]["sim_bridge"], o["restored"]["planner"],
                                      o["restored"]["supervisor"]]) + " |")
    a, b = rows[0][1]["coverage"], rows[-1][1]["coverage"]
    out += ["", f"coverage difference (faults − clean): {_num(None if a is None or b is None else b - a, '+.2f')} points"]
    faults = runs[-1]
    out += ["", "| killed | pid | at (wall s after the clock started) | restarted after (s) |", "|---|---|---|---|"]
    out += [f"| {k.name} | {k.pid} | {k.at_s:.0f} | {_num(k.back_after_s, '.1f')} |" for k in faults.kills]
    if faults.missed:
        out += ["", "not killed (not running at its turn, or the mission had ended): " + ", ".join(faults.missed)]
    out += ["", "unanswered calls: the simulator's lockstep.no_answer.<service> counter (a call to it that came "
            "back unanswered: the step waited for it to be back and handed it the same messages again); messages "
            "waited for in vain: a sequenced service's dropped.never_arrived counters (handed a message it never "
            "got, not even from the publisher's cache, it waits call_timeout_s / 4 for it)."]
    return "\n".join(out) + "\n"


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    targets = args.only.split(",") if args.only else [*mission_services("sge"), ROUTER.name]
    clean, faults = Run("clean", args.out / "clean"), Run("faults", args.out / "faults")
    print(f"sge bench faults: clean run in {clean.results}", file=sys.stderr, flush=True)
    run_mission(args, clean, [], 0.0)
    print(f"sge bench faults: clean run took {clean.wall_s:.0f} s wall ({clean.active_s:.0f} s after the clock "
          f"started); now killing {', '.join(targets)} in turn", file=sys.stderr, flush=True)
    run_mission(args, faults, targets, clean.active_s)
    text = table(args, [clean, faults])
    (args.out / "faults.md").write_text(text)
    print(text)
    return 0 if faults.rc == 0 and not faults.missed else 1
