"""``sge run``: a full mission, every service its own process over Zenoh, with live progress and results."""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import sys
import time
from dataclasses import replace
from pathlib import Path

import yaml

from app import access, preflight
from app import launch_config as topo
from app.launcher import Launcher
from app.mission.config import MissionConfig
from app.mission.latency import LatencyProbe
from app.mission.live import ProgressView
from app.mission.monitor import Monitor
from app.mission.report import write_results
from app.mission.variants import ABLATIONS, PLANNERS, run_values
from app.services import EXTRAS, SERVICES, mission_services
from sge.bus.session import ZenohBus
from sge.runtime import StopRequest
from sge.settings import ZenohSettings, deep_merge, read_yaml

RECORDING = "recording.mcap"
VIZ_VALUES = {"sampler": {"debug": True}}  # the live view shows the sampler's panels: labels, utility, samples
STALL_S = 180.0  # wall seconds without sim-time progress before a lock-stepped mission is given up


class WallLimit:
    """Lock-stepped, a mission may be slow but must move: ``limit_s`` of wall time without sim-time
    progress ends it. Free-running, ``limit_s`` bounds the whole run."""

    def __init__(self, limit_s: float, per_step: bool, clock=time.monotonic):
        self.limit_s, self.per_step, self.clock = limit_s, per_step, clock
        self.since, self.sim_time = clock(), -1.0

    def reached(self, sim_time: float) -> bool:
        if self.per_step and sim_time > self.sim_time:
            self.since, self.sim_time = self.clock(), sim_time
        return self.clock() - self.since > self.limit_s

    @property
    def reason(self) -> str:
        if self.per_step:
            return f"no sim-time progress for {self.limit_s:.0f} s of wall time (a service hangs?)"
        return "wall-clock limit reached (simulator slower than asked)"


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = preflight.Parser(prog="sge run", description="run a full SGE exploration mission in the simulator")
    p.add_argument("--world", default="campus", help="generator name (campus, forest_trail, mine, indoor, box) or a mesh file")
    p.add_argument("--seed", type=preflight.natural, default=0)
    p.add_argument("--planner", choices=list(PLANNERS), default="sge")
    p.add_argument("--ablation", action="append", default=[], choices=sorted(ABLATIONS))
    p.add_argument("--budget", type=preflight.positive, default=1800.0, help="sim seconds before the mission is stopped")
    p.add_argument("--rtf", type=preflight.positive, default=4.0, help="the simulator's real-time factor (lock-stepped: at most this)")
    p.add_argument("--lockstep", choices=["exact", "settle", "off"], default="exact",
                   help="exact: the simulator hands every message to the services in the in-memory bus's order "
                        "(the same mission as in memory); settle: they take messages as they come and each step "
                        "waits for all; off: it runs on its own timer whether or not they keep up, as on a robot")
    p.add_argument("--segmentation", choices=["oracle", "model"], default="oracle",
                   help="model: the trained network on the camera's RGB; oracle: the simulator's labels")
    p.add_argument("--remote", action="append", default=[], choices=sorted(SERVICES), metavar="SERVICE",
                   help="a service of the mission that runs on another machine (not started here), e.g. "
                        "segmentation on a GPU box; repeatable")
    p.add_argument("--router-config", type=Path,
                   help="Zenoh JSON5 file for the mission's router, e.g. a TLS listener for a GPU box; "
                        "its listen endpoints join the loopback one")
    p.add_argument("--tls", type=Path, metavar="DIR",
                   help="the certificates of `make certs`: every process joins over mutual TLS with its own, "
                        "and the router's access control (sge acl) lets each put only its own keys")
    p.add_argument("--odometry", choices=["ground_truth", "kiss_icp"], default="ground_truth",
                   help="kiss_icp: the services work from LiDAR odometry; ground_truth: from the simulator's pose")
    p.add_argument("--profile", choices=["full", "fast", "vlp16"], default="full",
                   help="fast: lighter sensors (benchmarks); vlp16: a VLP-16's 1800 columns at 10 Hz")
    p.add_argument("--record", action="store_true",
                   help="record every message into recording.mcap in the results folder (sge replay, Foxglove)")
    p.add_argument("--viz", type=int, nargs="?", const=8765, metavar="PORT",
                   help="serve the mission live to the Foxglove app on ws://127.0.0.1:PORT (default 8765)")
    p.add_argument("--results", type=Path, default=Path("results/mission"), help="results folder")
    p.add_argument("--robot", type=preflight.key_chunk, default="robot")
    p.add_argument("--verbose", action="store_true", help="echo every service's log lines here")
    return p.parse_args(argv)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def observers(mission: MissionConfig, args: argparse.Namespace) -> dict[str, dict]:
    """The processes that only watch the mission (recorder, live view) and their values; the simulator's
    clock waits for them, so they miss nothing."""
    out = {}
    if args.record:
        out["recorder"] = {"output": str(mission.results_dir / RECORDING)}
    if args.viz is not None:
        out["viz"] = {"live_port": args.viz}
    return out


def bus_settings(name: str, endpoint: str, tls: Path | None) -> ZenohSettings:
    """How a process of this run joins its bus: a peer on loopback, or a client with its certificate."""
    if tls:
        return access.client_settings(name, tls.resolve(), endpoint)
    return ZenohSettings(mode="peer", connect=[endpoint], listen=["tcp/127.0.0.1:0"])


def write_configs(mission: MissionConfig, out: Path, endpoint: str, watchers: dict[str, dict] | None = None,
                  tls: Path | None = None) -> None:
    """One YAML per service (and per watcher: the recorder, the live view, with their values): the
    deploy/config file, this mission's values, and this run's bus and folders. Every one is validated
    before any is written (``ConfigError``: the file and line, or the key)."""
    configs, watchers = {}, watchers or {}
    for name in [*mission_services(mission.planner), *watchers]:
        spec = SERVICES.get(name) or EXTRAS[name]
        base_file = topo.REPO / topo.NATIVE_CONFIG_DIR / f"{name}.yaml"
        run = deep_merge(run_values(mission, spec, mission.results_dir / "state", stepped=mission.stepped),
                         watchers.get(name, {}))
        if spec.drives_clock and watchers:
            run = deep_merge(run, {"lockstep": {"observers": list(watchers)}})
        run["zenoh"] = bus_settings(name, endpoint, tls).model_dump(
            mode="json", include={"mode", "connect", "listen", "tls"} if tls else {"mode", "connect", "listen"})
        spec.config_class.load(base_file if base_file.is_file() else None, **run)  # here, not in a child process
        configs[name] = deep_merge(read_yaml(base_file) if base_file.is_file() else {}, run)
    out.mkdir(parents=True, exist_ok=True)
    for name, values in configs.items():
        (out / f"{name}.yaml").write_text(yaml.safe_dump(values, sort_keys=False))


def topology(mission: MissionConfig, args: argparse.Namespace, out: Path, endpoint: str) -> list[topo.ProcessSpec]:
    """The processes to start here: the router and every service of the mission that is not remote."""
    names = mission_services(mission.planner)
    unknown = sorted(set(args.remote) - set(names))
    if unknown:
        raise ValueError(f"--remote {', '.join(unknown)}: not a service of this mission ({', '.join(names)})")
    zenoh_dir = topo.REPO / topo.NATIVE_ZENOH_DIR
    extra: list[str] = []
    if args.tls:
        if args.router_config:
            raise ValueError("--tls writes the router's config itself: leave out --router-config")
        preflight.check_certificates(args.tls, [*observers(mission, args), *names, access.OPERATOR])
        zenoh_dir = out / "zenoh"
        zenoh_dir.mkdir(exist_ok=True)
        (zenoh_dir / "router.json5").write_text(access.render(access.router_config(str(args.tls.resolve()), [endpoint])))
    elif args.router_config:
        listen = preflight.check_router_config(args.router_config, "--router-config")
        zenoh_dir = out / "zenoh"
        zenoh_dir.mkdir(exist_ok=True)
        shutil.copyfile(args.router_config, zenoh_dir / "router.json5")
        extra = [e for e in listen if e != endpoint]
    specs = topo.topology([*observers(mission, args), *(n for n in names if n not in args.remote)],
                          out / "config", zenoh_dir, endpoint)
    if extra:
        router = specs[0]
        specs[0] = replace(router, env={**router.env, "SGE_ROUTER_LISTEN": json.dumps([endpoint, *extra])})
    return specs


def prepare(args: argparse.Namespace, endpoint: str) -> tuple[MissionConfig, list[topo.ProcessSpec]]:
    """Everything checked, and the configs written, before any process starts; ValueError: what is wrong."""
    mission = MissionConfig(world=args.world, seed=args.seed, planner=args.planner, ablations=args.ablation,
                            budget_s=args.budget, real_time_factor=args.rtf, lockstep=args.lockstep, results_dir=args.results, robot=args.robot,
                            profile=args.profile, segmentation=args.segmentation, odometry=args.odometry,
                            overrides=VIZ_VALUES if args.viz is not None else {})
    preflight.check_world(mission.world)
    preflight.check_writable(mission.results_dir)
    specs = topology(mission, args, mission.results_dir, endpoint)
    write_configs(mission, mission.results_dir / "config", endpoint, observers(mission, args), args.tls)
    return mission, specs


def explorable_before_start(sim_config: Path) -> None:
    """The simulator's ground truth, computed here and cached, so that no service waits on it."""
    from sim_bridge.config import SimConfig
    from sim_bridge.metrics import explorable_cache, explorable_volume
    from sim_bridge.worlds import load_world

    c = SimConfig.load(sim_config)
    if not c.explorable_volume:
        return
    world = load_world(c.world, c.seed)
    if not explorable_cache(world, c.lidar, c.vehicle, c.cache_dir, c.explorable_spacing_m).is_file():
        print(f"sge run: the explorable volume of {world.name} (seed {c.seed}), from every reachable place "
              f"{c.explorable_spacing_m:g} m apart: once per world, seed and sensor, then from {c.cache_dir}",
              file=sys.stderr, flush=True)
    explorable_volume(world, c.lidar, c.vehicle, c.cache_dir, c.explorable_spacing_m)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    endpoint = f"{'tls' if args.tls else 'tcp'}/127.0.0.1:{free_port()}"
    try:
        mission, specs = prepare(args, endpoint)
    except ValueError as e:
        print(f"sge run: {e}", file=sys.stderr)
        return 2
    out = mission.results_dir
    shutil.rmtree(out / "state", ignore_errors=True)  # a new mission; saved state serves restarts within it
    shutil.rmtree(mission.sim_results_dir, ignore_errors=True)  # so map.png never shows the last mission's
    (out / RECORDING).unlink(missing_ok=True)  # the last mission's, as its other results are replaced
    log_file = open(out / "services.log", "w")

    def sink(line: str) -> None:
        log_file.write(line + "\n")
        log_file.flush()
        if args.verbose or line.startswith("[launch]"):
            print(line, file=sys.stderr, flush=True)

    if args.remote and mission.lockstep == "exact":
        flags = " ".join(f"SGE_{name.upper()}_SEQUENCED=true" for name in args.remote)
        print(f"sge run: --lockstep exact: start the remote services with {flags}, so that they take messages "
              "in the simulator's order (or run with --lockstep off, as a robot does)", file=sys.stderr)
    tools = "mutual TLS; the router's refusals are in services.log" if args.tls else \
        f"sge record, sge viz, sge replay: --connect {endpoint}"
    print(f"sge run: the mission's bus is {endpoint} ({tools})"
          + (f"; live view on ws://127.0.0.1:{args.viz}" if args.viz is not None else ""), file=sys.stderr)
    if "sim_bridge" not in args.remote:
        explorable_before_start(out / "config" / "sim_bridge.yaml")
    launcher = Launcher(specs, sink=sink)
    stop = StopRequest("sge run")
    launcher.start()

    bus = ZenohBus(mission.robot, bus_settings(access.OPERATOR, endpoint, args.tls))
    monitor, probe = Monitor(bus), LatencyProbe(bus)
    wall = WallLimit(STALL_S, per_step=True) if mission.stepped else \
        WallLimit(mission.budget_s / mission.real_time_factor * 2 + 120, per_step=False)
    reason = ""
    try:
        with ProgressView(f"{mission.label} on {mission.world} (seed {mission.seed})") as view:
            while not reason:
                bus.spin(lambda: False, max_seconds=0.5)
                view.update(monitor.record)
                if not launcher.poll():
                    reason = f"service {launcher.failed} failed for good" if launcher.failed else "all services exited"
                elif monitor.complete:
                    reason = "complete: " + monitor.record.progress.reason
                elif monitor.record.sim_time >= mission.budget_s:
                    reason = f"time budget of {mission.budget_s:.0f} s sim reached"
                elif stop.is_set():
                    reason = f"stopped by {stop.signal_name}"
                elif wall.reached(monitor.record.sim_time):
                    reason = wall.reason
    finally:
        launcher.stop()
        bus.spin(lambda: False, max_seconds=0.3)
        bus.close()
        log_file.close()
    latency = probe.report()
    result = write_results(out, mission, monitor.record, {"end": reason, "latency": latency, "transport": "zenoh",
                                                           "monitor_dropped": monitor.dropped})
    print(json.dumps({k: result[k] for k in ("explored_volume", "coverage", "distance", "time", "stuck_events")}))
    print(f"mission ended: {reason}; results in {out}", file=sys.stderr)
    if launcher.failed:
        print(f"sge run: {launcher.failed} failed for good; see {out / 'services.log'}", file=sys.stderr)
        return 1
    return 0
