"""``sge bench record FILE``: what recording costs, configuration against configuration, side by side.

``sge replay`` plays FILE's SGE messages at ``--rate`` through a router, and one recorder process per
configuration (compression and Foxglove views) records the same stream at once; the table gives each
one's CPU share of one core over the replay, its file size per minute and the messages it recorded.
The first row, no compression and no views, is the floor: receiving and writing alone.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from app import launch_config as topo
from app.launcher import Launcher
from app.mission.cli import free_port

CONFIGS = {  # label: recorder values
    "none, no views": {"compression": "none", "foxglove": False},
    "lz4, no views": {"compression": "lz4", "foxglove": False},
    "lz4, views 1 Hz": {"compression": "lz4", "view_rate_hz": 1.0},
    "zstd, views 1 Hz": {"compression": "zstd", "view_rate_hz": 1.0},
    "zstd, views 2 Hz": {"compression": "zstd", "view_rate_hz": 2.0},
}
TICKS = os.sysconf("SC_CLK_TCK")


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge bench record", description=__doc__.splitlines()[0])
    p.add_argument("file", type=Path, help="an SGE recording to play (sge run --record)")
    p.add_argument("--rate", type=float, default=4.0, help="times real time (sim seconds per second)")
    p.add_argument("--seconds", type=float, default=120.0, help="wall seconds of replay measured")
    p.add_argument("--out", type=Path, default=Path("results/bench/record"))
    return p.parse_args(argv)


def cpu_seconds(pid: int) -> float:
    """utime + stime of a process, all its threads."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def recorders(endpoint: str, out: Path) -> list[topo.ProcessSpec]:
    [spec] = topo.topology(["recorder"], router_listen=None)
    specs = []
    for i, values in enumerate(CONFIGS.values()):
        env = {f"SGE_RECORDER_{k.upper()}": str(v).lower() if isinstance(v, bool) else str(v) for k, v in values.items()}
        env |= {"SGE_RECORDER_OUTPUT": str(out / f"{i}.mcap"), "SGE_RECORDER_ZENOH__CONNECT": json.dumps([endpoint])}
        specs.append(topo.ProcessSpec(f"recorder-{i}", spec.argv, env))
    return specs


def _problems(line: str) -> None:
    if "WARNING" in line or "ERROR" in line or "cannot" in line or "crashed" in line:
        print(line, file=sys.stderr)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = topo.topology([], router_listen=endpoint)
    with tempfile.TemporaryDirectory() as scratch, Launcher(router + recorders(endpoint, Path(scratch)),
                                                            sink=_problems) as launcher:
        launcher.start()
        time.sleep(8.0)  # the recorders import and join
        pids = {name: pid for name, pid in launcher.pids().items() if name.startswith("recorder-")}
        replay = subprocess.Popen([sys.executable, "-m", "app.cli", "replay", str(args.file), "--rate", str(args.rate),
                                   "--connect", endpoint], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        start, begun = {n: cpu_seconds(p) for n, p in pids.items()}, time.monotonic()
        time.sleep(args.seconds)
        used = {n: cpu_seconds(p) - start[n] for n, p in pids.items()}
        wall = time.monotonic() - begun
        replay.terminate()
        replay.wait(timeout=30)
        launcher.stop()
        sizes = [(Path(scratch) / f"{i}.mcap").stat().st_size for i in range(len(CONFIGS))]
    rows = ["| recorder | CPU, % of one core | MB per minute |", "|---|---:|---:|"]
    for i, label in enumerate(CONFIGS):
        rows.append(f"| {label} | {100 * used[f'recorder-{i}'] / wall:.1f} | {sizes[i] / 1e6 * 60 / wall:.0f} |")
    text = f"{args.file} at {args.rate}x, {wall:.0f} s, {len(CONFIGS)} recorders at once\n\n" + "\n".join(rows)
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "record.md").write_text(text + "\n")
    return 0
