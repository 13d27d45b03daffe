"""``sge bench manager``: ms per message of the validator and the supervisor, next to their targets.

Scans are registered VLP-16-like sweeps (16 beams x 900 columns, world frame) ray-cast in a world from
sim_bridge along a loop at 1 m/s, 5 Hz; with --synthetic, the same ring over a ground plane with boxes.
Each scan is followed by a batch of candidates on the surface 2-12 m around the robot, as the sampler
sends them. The full-grid classification (what the validator ran per batch before it went lazy) is
timed on the same batches as the reference, and every lazy verdict is checked against it.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from schemas import Header, NavStatus, Odometry, Plan, PointCloud, Pose, WaypointCandidates
from schemas.keys import NAV_STATUS, ODOM, PLAN, REGISTERED_SCAN
from services.supervisor.config import SupervisorConfig
from services.supervisor.core import Supervisor
from services.supervisor.explored import ExploredRegion
from services.supervisor.node import SupervisorNode
from services.validator.config import ValidatorConfig
from services.validator.core import Validator
from sge.bus import MemoryHub

TARGETS_MS = {"scan_update": 3.0, "validate_batch": 2.0, "explored_update": 2.0, "persist_per_message": 0.5}
SCAN_HZ, ODOM_HZ, PLAN_HZ, STATUS_HZ, SPEED = 5.0, 20.0, 5.0, 2.0, 1.0


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge bench manager", description=__doc__.splitlines()[0])
    p.add_argument("--world", default="forest_trail", help="sim_bridge world the scans are ray-cast in")
    p.add_argument("--synthetic", action="store_true", help="ring scans over a ground plane with boxes instead")
    p.add_argument("--columns", type=int, default=900, help="LiDAR columns (900: the simulator's, ~9.4k points)")
    p.add_argument("--scans", type=int, default=150, help="scans along the loop (5 Hz, 0.2 m apart)")
    p.add_argument("--candidates", type=int, default=8, help="candidates per batch")
    p.add_argument("--persist-seconds", type=float, default=120.0, help="message time of the persistence run")
    p.add_argument("--preload-voxels", type=int, default=15000, help="explored set size before it (late mission)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("results/bench/manager.json"))
    return p.parse_args(argv)


def loop(n: int, centre: np.ndarray, radius: float = 12.0) -> tuple[np.ndarray, np.ndarray]:
    """Robot xy and yaw every 0.2 m along a circle."""
    angle = np.arange(n) * (SPEED / SCAN_HZ) / radius
    xy = centre + radius * np.stack([np.cos(angle), np.sin(angle)], axis=1)
    return xy, angle + np.pi / 2


def world_scenes(args: argparse.Namespace) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    from sim_bridge.config import LidarSettings
    from sim_bridge.sensors import Lidar, base_matrix
    from sim_bridge.worlds import make_world

    world, rng = make_world(args.world, args.seed), np.random.default_rng(args.seed)
    lidar = Lidar(LidarSettings(columns=args.columns))
    xy, yaw = loop(args.scans, np.asarray(world.spawn[:2]) - [12.0, 0.0])  # a loop through the spawn point
    ground = world.surface_below(xy, 50.0)[0]
    scenes = []
    for (x, y), z, a in zip(xy, ground, yaw, strict=True):
        points = lidar.scan(world, base_matrix(x, y, z, a), rng).world.astype(np.float32)
        around = np.array([x, y]) + polar(rng, args.candidates)
        cz = world.surface_below(around, z + 10.0)[0] + rng.normal(0.0, 0.05, args.candidates)
        scenes.append((np.array([x, y, z]), points, np.column_stack([around, cz])))
    return scenes


def polar(rng: np.random.Generator, n: int) -> np.ndarray:
    r, a = rng.uniform(2.0, 12.0, n), rng.uniform(-np.pi, np.pi, n)
    return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)


def ring_hits(origin: np.ndarray, dirs: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Range of each ray to the ground plane z = 0 or the nearest box (slab test); inf on a miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(dirs[:, 2] < 0, -origin[2] / dirs[:, 2], np.inf)
        for lo, hi in boxes:
            t0, t1 = (lo - origin) / dirs, (hi - origin) / dirs
            near, far = np.nanmax(np.minimum(t0, t1), axis=1), np.nanmin(np.maximum(t0, t1), axis=1)
            t = np.where((near <= far) & (near > 0) & (near < t), near, t)
    return np.where(t < 100.0, t, np.inf)


def synthetic_scenes(args: argparse.Namespace) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(args.seed)
    el, az = np.meshgrid(np.radians(np.linspace(-15, 15, 16)), np.arange(args.columns) * 2 * np.pi / args.columns)
    dirs = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1).reshape(-1, 3)
    corners = rng.uniform(-25, 25, (12, 2))
    sizes = rng.uniform([0.5, 0.5, 0.2], [3.0, 3.0, 2.0], (12, 3))
    boxes = [(np.r_[c, 0.0], np.r_[c + s[:2], s[2]]) for c, s in zip(corners, sizes, strict=True)]
    xy, _ = loop(args.scans, np.zeros(2))
    scenes = []
    for x, y in xy:
        origin = np.array([x, y, 0.75])
        t = ring_hits(origin, dirs, np.array(boxes))
        hit = np.isfinite(t)
        points = (origin + dirs[hit] * (t[hit, None] + rng.normal(0.0, 0.008, (hit.sum(), 1)))).astype(np.float32)
        cands = np.column_stack([np.array([x, y]) + polar(rng, args.candidates), rng.normal(0.0, 0.05, args.candidates)])
        scenes.append((np.array([x, y, 0.0]), points, cands))
    return scenes


class Samples:
    """Wall and thread-CPU ms per call: on a shared machine the gap between the two is preemption."""

    def __init__(self) -> None:
        self.wall: list[float] = []
        self.cpu: list[float] = []

    def time(self, fn, *args):
        wall, cpu = time.perf_counter(), time.thread_time()
        result = fn(*args)
        self.wall.append((time.perf_counter() - wall) * 1e3)
        self.cpu.append((time.thread_time() - cpu) * 1e3)
        return result


def bench_validator(scenes) -> dict:
    validator, supervisor = Validator(ValidatorConfig()), Supervisor(SupervisorConfig())
    scan, lazy, full, mismatches, verdicts = Samples(), Samples(), Samples(), 0, []
    for i, (robot, points, cands) in enumerate(scenes):
        stamp = i / SCAN_HZ
        validator.set_robot(robot)
        scan.time(validator.add_scan, PointCloud(header=Header(stamp=stamp), xyz=points))
        supervisor.observe_odom(stamp, robot)
        supervisor.observe_scan(stamp, points, None)
        for update in supervisor.take().explored:
            validator.add_explored(update)
        batch = WaypointCandidates(header=Header(stamp=stamp), points=cands, utility=np.ones(len(cands), np.float32),
                                   pixels=np.zeros((len(cands), 2), np.int32))
        _, verdict = lazy.time(validator.validate, batch)
        reference = full.time(validator.traversability.classify_full, cands)
        mismatches += int(np.sum(validator.traversability.classify(cands) != reference))
        verdicts += verdict.reasons.tolist()
    reasons = {r or "valid": verdicts.count(r) for r in set(verdicts)}
    return {"scan_update": scan, "validate_batch": lazy, "full_grid_classify": full,
            "lazy_vs_full_mismatches": mismatches, "verdicts": reasons,
            "points_per_scan": float(np.mean([len(s[1]) for s in scenes]))}


def bench_explored(scenes) -> dict:
    supervisor, samples = Supervisor(SupervisorConfig()), Samples()
    for i, (robot, points, _) in enumerate(scenes):
        supervisor.observe_odom(i / SCAN_HZ, robot)
        samples.time(supervisor.observe_scan, i / SCAN_HZ, points, None)
        supervisor.take()
    return {"explored_update": samples, "explored_voxels": len(supervisor.mission.explored)}


def preloaded(count: int, rng: np.random.Generator) -> ExploredRegion:
    """A late mission's explored set: a band of ground voxels along a long drive, some obstacles above."""
    xy = np.unique(rng.integers(-300, 300, (count * 2, 2)), axis=0)[:count]
    z = rng.integers(-1, 2, (len(xy), 1))
    return ExploredRegion.from_state({"voxel_size": 1.0, "radius": 3.0, "voxels": np.column_stack([xy, z]).tolist()})


def bench_persistence(scenes, args: argparse.Namespace) -> dict:
    """The supervisor node on the in-memory bus with a state folder, fed odometry, scans, plans, statuses."""
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory(prefix="sge-bench-") as state_dir:
        hub = MemoryHub()
        node = SupervisorNode(hub.bus(), SupervisorConfig(state_dir=state_dir))
        node.mission.explored = preloaded(args.preload_voxels, rng)
        per_message, inner = Samples(), node._persist
        node._persist = lambda now: per_message.time(inner, now)
        io = hub.bus()
        route = np.array([s[0] for s in scenes])
        send = lambda topic, msg: (io.publish(topic, msg), hub.drain())  # noqa: E731
        steps = int(args.persist_seconds * ODOM_HZ)
        for k in range(steps):
            t = k / ODOM_HZ
            robot = route[int(t * SCAN_HZ) % len(route)]
            send(ODOM, Odometry(header=Header(stamp=t), pose=Pose.planar(robot[0], robot[1])))
            if k % int(ODOM_HZ / SCAN_HZ) == 0:
                send(REGISTERED_SCAN, PointCloud(header=Header(stamp=t), xyz=scenes[int(t * SCAN_HZ) % len(scenes)][1]))
            if k % int(ODOM_HZ / PLAN_HZ) == 0:
                ahead = int(t * SCAN_HZ) // 40 * 40 + 40  # a goal 8 m ahead, the next one once it is reached
                goal = route[ahead % len(route)]
                send(PLAN, Plan(ids=np.array([ahead]), points=goal[None, :], source_stamps=np.array([t])))
            if k % int(ODOM_HZ / STATUS_HZ) == 0 and node.mission.active is not None:
                send(NAV_STATUS, NavStatus(header=Header(stamp=t), goal_id=node.mission.active.goal_id, state="active",
                                           path_length=8.0, distance_remaining=4.0))
        goals = node.mission.goal_counter
        node.close()
    writes = [ms for ms in per_message.wall if ms > 0.05]
    return {"persist_per_message": per_message, "messages": len(per_message.wall), "writes": len(writes),
            "write_p50_ms": float(np.percentile(writes, 50)) if writes else 0.0, "goals": goals}


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    load_before = os.getloadavg()
    try:
        scenes = None if args.synthetic else world_scenes(args)
    except ImportError:  # the simulator's ray caster (embreex) is not installed
        scenes = None
    source = f"ray-cast in {args.world}" if scenes else "synthetic ring over boxes"
    scenes = scenes or synthetic_scenes(args)
    validator = bench_validator(scenes)
    explored = bench_explored(scenes)
    persistence = bench_persistence(scenes, args)
    series = {**validator, **explored, **persistence}
    q = lambda xs, p: float(np.percentile(xs, p))  # noqa: E731
    table = Table(title=f"manager: ms per message, one core ({source}, {validator['points_per_scan']:.0f} points/scan)")
    for col in ("stage", "p50", "p95", "mean", "cpu p50", "cpu p95", "target", "met"):
        table.add_column(col, justify="right")
    rows = {}
    for key, label in (("scan_update", "validator scan update"), ("validate_batch", f"validate {args.candidates}-candidate batch"),
                       ("full_grid_classify", "  reference: full-grid classify"), ("explored_update", "supervisor explored update"),
                       ("persist_per_message", "supervisor persistence / message")):
        wall, cpu = series[key].wall, series[key].cpu
        target = TARGETS_MS.get(key)
        amortised = key == "persist_per_message"  # its target is the mean: most messages write nothing
        value = float(np.mean(wall)) if amortised else q(wall, 50)
        rows[key] = {"p50_ms": q(wall, 50), "p95_ms": q(wall, 95), "mean_ms": float(np.mean(wall)), "cpu_p50_ms": q(cpu, 50),
                     "cpu_p95_ms": q(cpu, 95), "target_ms": target, "met": None if target is None else value <= target}
        met = "" if target is None else ("yes" if value <= target else "NO")
        target_text = "" if target is None else f"{target:.1f} {'mean' if amortised else 'p50'}"
        table.add_row(label, *(f"{v:.2f}" for v in (q(wall, 50), q(wall, 95), np.mean(wall), q(cpu, 50), q(cpu, 95))),
                      target_text, met)
    console = Console(width=160)
    console.print(table)
    ratio = rows["full_grid_classify"]["p50_ms"] / rows["validate_batch"]["p50_ms"]
    console.print(f"full-grid / lazy validate p50: {ratio:.1f}x; lazy vs full mismatches: {validator['lazy_vs_full_mismatches']}; "
                  f"verdicts {validator['verdicts']}")
    console.print(f"persistence: {persistence['writes']} writes in {persistence['messages']} messages "
                  f"({args.persist_seconds:g} s, {persistence['goals']} goals, {args.preload_voxels} preloaded voxels), "
                  f"write p50 {persistence['write_p50_ms']:.2f} ms; "
                  f"explored set after the loop {explored['explored_voxels']} voxels; load average {load_before} -> {os.getloadavg()}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    summary = {"rows": rows, "source": source, "points_per_scan": validator["points_per_scan"], "verdicts": validator["verdicts"],
               "lazy_vs_full_mismatches": validator["lazy_vs_full_mismatches"], "persistence_writes": persistence["writes"],
               "persistence_messages": persistence["messages"], "args": vars(args) | {"out": str(args.out)}}
    args.out.write_text(json.dumps(summary, indent=2))
    console.print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(__import__("sys").argv[1:]))
