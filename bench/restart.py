"""``sge bench restart``: does a service restarted from its saved state carry on the same mission?

In memory (one process, virtual time: no message is lost, nothing but the restart differs), the mission
runs undisturbed, then once per service and time with that service replaced at that sim time by a
fresh node restored from its state folder (its old bus closed first, as by ``kill -9``: no last save).
A table compares each run's coverage with the undisturbed one (``<out>/restart.md``).
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from app.mission.config import MissionConfig
from app.mission.monitor import MissionRecord, Monitor
from app.mission.variants import run_values
from app.services import SERVICES, mission_services
from sge.bus import MemoryHub


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge bench restart", description=__doc__.splitlines()[0])
    p.add_argument("--world", default="campus")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budget", type=float, default=300.0, help="sim seconds")
    p.add_argument("--services", default="planner,supervisor", help="comma-separated services that keep state")
    p.add_argument("--at", default="100,150,220", help="comma-separated sim times of the restart")
    p.add_argument("--out", type=Path, default=Path("results/bench/restart"))
    return p.parse_args(argv)


def mission_with_restart(mission: MissionConfig, state: Path, victim: str | None, at: float) -> MissionRecord:
    """The mission with ``victim`` restarted from ``state`` at sim time ``at``."""
    shutil.rmtree(state, ignore_errors=True)
    hub = MemoryHub(mission.robot)
    monitor = Monitor(hub.bus())

    def start(name: str):
        spec = SERVICES[name]
        values = {**run_values(mission, spec, state, stepped=True), **spec.virtual_time}
        return spec.node_class(hub.bus(), spec.config_class.load(None, **values))

    nodes = {name: start(name) for name in mission_services(mission.planner)}
    sim = nodes["sim_bridge"]
    if victim is not None:
        hub.run(until=lambda: sim.finished, max_time=at)
        nodes[victim].bus.close()
        nodes[victim] = start(victim)
    hub.run(until=lambda: monitor.complete or sim.finished, max_time=mission.budget_s + 1.0)
    return monitor.record


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    mission = MissionConfig(world=args.world, seed=args.seed, budget_s=args.budget, lockstep="off")  # one process: in step
    state = args.out / "state"
    clean = mission_with_restart(mission, state, None, 0.0).metrics.coverage
    rows = [f"# sge bench restart: {args.world} seed {args.seed}, budget {args.budget:.0f} s sim, in memory", "",
            f"undisturbed coverage: {clean:.2f} %", "",
            "| restarted | at (sim s) | coverage % | points |", "|---|---|---|---|"]
    for victim in args.services.split(","):
        if not SERVICES.get(victim) or not SERVICES[victim].keeps_state:
            print(f"sge bench restart: {victim} is not a service that keeps state", file=sys.stderr)
            return 2
        for at in map(float, args.at.split(",")):
            coverage = mission_with_restart(mission, state, victim, at).metrics.coverage
            rows.append(f"| {victim} | {at:.0f} | {coverage:.2f} | {coverage - clean:+.2f} |")
            print(rows[-1], file=sys.stderr, flush=True)
    text = "\n".join(rows) + "\n"
    (args.out / "restart.md").write_text(text)
    print(text)
    return 0
