"""``sge``: the user's front door. Each subcommand lives in the module that owns it."""

from __future__ import annotations

import importlib
import sys

COMMANDS: dict[str, tuple[str, str]] = {
    "run": ("app.mission.cli", "run a full exploration mission (all services over Zenoh) and write results"),
    "launch": ("app.launcher", "start the service topology as native processes"),
    "service": ("app.service_cli", "run one service in this process: sge service sampler [--config ...]"),
    "sim": ("sim_bridge.cli", "simulator tools: view, dataset"),
    "seg": ("app.seg.cli", "learned segmentation: dataset, train, eval"),
    "sampler": ("services.sampler.cli", "sampler tools: explain a saved frame"),
    "odom": ("app.odom.cli", "LiDAR odometry: evaluate KISS-ICP against ground truth"),
    "record": ("app.bridges.record:record", "record a mission into MCAP: sge record OUT.mcap [--keys K]"),
    "replay": ("app.bridges.replay", "republish an MCAP recording or a ROS bag: sge replay FILE [--rate R]"),
    "viz": ("app.bridges.record:viz", "serve a mission live to the Foxglove app over WebSocket"),
    "config": ("app.config_cli", "change a running service's configuration: sge config SERVICE KEY=VALUE ..."),
    "acl": ("app.access", "write the router's mutual-TLS, default-deny access control: sge acl [--out FILE]"),
    "tsp": ("services.planner.cli", "solve a TSPLIB file with the planner core"),
    "bench": ("bench.cli", "benchmarks: codec, sim, sampler, planner, exploration, seg, faults, fuzz, restart, odom, replay"),
}


def usage() -> str:
    lines = ["usage: sge <command> [args]", "", "commands:"]
    lines += [f"  {name:<9} {help_}" for name, (_, help_) in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print(usage())
        return 0
    if argv[0] not in COMMANDS:
        print(f"sge: unknown command {argv[0]!r}\n\n{usage()}", file=sys.stderr)
        return 2
    name, _, function = COMMANDS[argv[0]][0].partition(":")
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as e:
        if e.name is None or not name.startswith(e.name):
            raise
        print(f"sge {argv[0]}: not available yet ({name} does not exist in this checkout)", file=sys.stderr)
        return 2
    return int(getattr(module, function or "main")(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())
