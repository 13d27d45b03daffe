"""``sge bench replay FILE``: the sampler, validator and planner rerun on a recording, against what they did live.

A router and the three services start as their own processes (with the recorded mission's configs when
``--configs`` names its ``config/`` folder, keeping no state), ``sge replay`` plays everything else of
FILE at ``--rate`` keeping step with them (``--lockstep``; ``--free``: not, as a robot's services run),
and the table puts the candidate sets, validated batches and plans the fresh services publish beside the
recording's own counts (``<out>/replay.md``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

from mcap.records import Channel, Message

from app import launch_config as topo
from app.bridges.recording import Report
from app.launcher import Launcher
from app.mission.cli import free_port
from schemas.keys import CANDIDATES, PLAN, WAYPOINTS, parse_key
from sge.bus.session import ZenohBus
from sge.settings import ZenohSettings
from sim_bridge.reading import mcap_records

RERUN = ("sampler", "validator", "planner")
COUNTED = (CANDIDATES, WAYPOINTS, PLAN)
QUIET_S = 5.0  # wall seconds without a new message from the services after the replay: they are done


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge bench replay", description=__doc__.splitlines()[0])
    p.add_argument("file", type=Path, help="an SGE recording (sge run --record)")
    p.add_argument("--rate", type=float, default=10.0, help="times the pace it was recorded at (a cap when kept in step)")
    p.add_argument("--configs", type=Path, help="the recorded mission's config/ folder (default deploy/config)")
    p.add_argument("--free", action="store_true", help="free-running services, the replay paced by --rate alone")
    p.add_argument("--out", type=Path, default=Path("results/bench/replay"))
    return p.parse_args(argv)


def live_counts(path: Path) -> Counter:
    """Messages per counted topic in the recording, by channel (not decoded: a whole mission reads in seconds)."""
    report, topics, counts = Report(), {}, Counter()
    for _, record in mcap_records(path, report):
        if isinstance(record, Channel):
            parsed = parse_key(record.topic)
            topics[record.id] = parsed[1].path if parsed and parsed[1] in COUNTED else None
        elif isinstance(record, Message) and topics.get(record.channel_id):
            counts[topics[record.channel_id]] += 1
    if report.counts:
        print(f"recording: {dict(report.counts)} left out", file=sys.stderr)
    return counts


def services(endpoint: str, configs: Path | None, state: Path, free: bool) -> list[topo.ProcessSpec]:
    """The three services behind a router on ``endpoint``, sequenced unless ``free``, their state in a scratch folder."""
    specs = topo.topology(list(RERUN), configs or topo.NATIVE_CONFIG_DIR, topo.NATIVE_ZENOH_DIR, endpoint, state)
    sequenced = {f"SGE_{name.upper()}_SEQUENCED": str(not free).lower() for name in RERUN}
    return [replace(s, env={**s.env, **sequenced}) for s in specs]


def _problems(line: str) -> None:
    if "WARNING" in line or "ERROR" in line or "cannot" in line or "crashed" in line:
        print(line, file=sys.stderr)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    live = live_counts(args.file)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    replayed: Counter = Counter()
    last = [time.monotonic()]

    def count(key: str, *_) -> None:
        replayed[key.split("/", 2)[2]] += 1
        last[0] = time.monotonic()

    with tempfile.TemporaryDirectory() as state, Launcher(services(endpoint, args.configs, Path(state), args.free),
                                                          sink=_problems) as launcher:
        launcher.start()
        bus = ZenohBus("robot", ZenohSettings(mode="peer", connect=[endpoint], listen=["tcp/127.0.0.1:0"]))
        for topic in COUNTED:
            bus.subscribe_raw(topic.key("robot"), count)
        if args.free:
            which = [arg for name in RERUN for arg in ("--skip", f"{name}/**")]
        else:
            which = ["--lockstep", ",".join(RERUN)]  # which leaves their recorded outputs out too
        which += ["--skip", "diagnostics/*"]
        started = time.monotonic()
        said = Path(state) / "replay.log"
        replay = subprocess.Popen([sys.executable, "-m", "app.cli", "replay", str(args.file), "--rate", str(args.rate),
                                   "--connect", endpoint, *which, *sum((["--wait-for", n] for n in RERUN), [])],
                                  stderr=open(said, "w"))
        while replay.poll() is None or time.monotonic() - last[0] < QUIET_S:
            bus.spin(lambda: False, max_seconds=0.5)
        said = said.read_text().strip()
        wall = time.monotonic() - started
        bus.close()
    print(said.splitlines()[-1] if said else "replay said nothing", file=sys.stderr)
    rows = [(t.path, live[t.path], replayed[t.path]) for t in COUNTED]
    table = ["| stream | live | replayed | replayed / live |", "|---|---:|---:|---:|"]
    table += [f"| {path} | {a} | {b} | {b / a:.3f} |" if a else f"| {path} | 0 | {b} | - |" for path, a, b in rows]
    text = f"{args.file}, --rate {args.rate}{' --free' if args.free else ''}, {wall:.0f} s wall\n\n" + "\n".join(table)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "replay.md").write_text(text + "\n")
    (args.out / "replay.json").write_text(json.dumps({"file": str(args.file), "rate": args.rate, "free": args.free, "wall_s": wall,
                                                      "live": dict(live), "replayed": dict(replayed)}, indent=1))
    return replay.returncode
