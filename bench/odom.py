"""``sge bench odom``: the odometry service's registration against calling kiss_icp directly.

Per world, a short mission with ground-truth odometry records its distorted sweeps (default: the
vlp16 profile, 16 x 1800 at 10 Hz) and wheel odometry. Then, sweep by sweep and in turn, the same
sweep goes to ``KissICP.register_frame`` (the reference: its own deskew, every point, its constant
velocity prior) and to the odometry service's handler (checks, deskew, ground cut, wheel prior,
registration, the height from the ground, health, the published messages). CPU time per sweep, one
thread each; ATE of both.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core (before numpy loads)

import argparse
import time
from pathlib import Path

import numpy as np
from kiss_icp.kiss_icp import KissICP
from rich.console import Console
from rich.table import Table

from app.odom.evaluate import TRUTH_TOLERANCE_S, drive
from app.odom.trajectory import errors
from schemas.keys import LIDAR, ODOM, POSE_GT, WHEEL_ODOM
from services.odometry.config import OdometryConfig
from services.odometry.lidar_odometry import kiss_config
from services.odometry.node import OdometryNode
from sge.bus import MemoryHub
from sge.pose_buffer import PoseBuffer

DEFAULT_WORLDS = ("campus", "mine", "indoor", "forest_trail")


def record(world: str, seconds: float, profile: str, out: Path):
    sweeps, wheel, truth = [], [], PoseBuffer(1_000_000)
    drive(world, 0, seconds, profile, out / world, [(LIDAR, sweeps.append), (WHEEL_ODOM, wheel.append),
                                                     (POSE_GT, lambda m: truth.add(m.stamp, m.pose))])
    return sweeps, wheel, truth


def compare(sweeps, wheel, truth) -> dict:
    config = OdometryConfig(source="kiss_icp")
    reference_config = kiss_config(config)
    reference_config.data.deskew = True  # the service deskews itself, before its ground cut
    reference = KissICP(reference_config)
    hub = MemoryHub()
    node = OdometryNode(hub.bus(), config)
    ours: dict[float, np.ndarray] = {}
    hub.bus().subscribe(ODOM, lambda m: ours.__setitem__(m.stamp, m.pose.matrix()))
    mount = sweeps[0].sensor_pose.matrix()
    ref_ms, node_ms, ref_poses = [], [], {}
    wheel_at = iter(wheel)
    pending = next(wheel_at, None)
    for scan in sweeps:
        end = scan.stamp + float(scan.time.max())
        while pending is not None and pending.stamp <= end + TRUTH_TOLERANCE_S:
            node.on_wheel(pending)
            pending = next(wheel_at, None)
        start = time.process_time()
        reference.register_frame(scan.xyz.astype(np.float64), scan.time.astype(np.float64))
        ref_ms.append((time.process_time() - start) * 1e3)
        ref_poses[end] = reference.last_pose @ np.linalg.inv(mount)
        start = time.process_time()
        node.on_scan(scan)
        node_ms.append((time.process_time() - start) * 1e3)
        hub.drain()
    gt = np.array([truth.at(t, TRUTH_TOLERANCE_S).matrix() for t in ref_poses])
    return {"sweeps": len(sweeps), "points": float(np.mean([len(s.xyz) for s in sweeps])),
            "ref_ms": float(np.median(ref_ms)), "node_ms": float(np.median(node_ms)),
            "ref_ate": errors(np.array(list(ref_poses.values())), gt).ate_rmse_pct,
            "node_ate": errors(np.array([ours[t] for t in sorted(ours)]),
                               np.array([truth.at(t, TRUTH_TOLERANCE_S).matrix() for t in sorted(ours)])).ate_rmse_pct}


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sge bench odom", description=__doc__.split("\n\n")[0])
    p.add_argument("--worlds", default=",".join(DEFAULT_WORLDS))
    p.add_argument("--seconds", type=float, default=60.0, help="sim time of each recorded drive")
    p.add_argument("--profile", choices=["full", "fast", "vlp16"], default="vlp16")
    p.add_argument("--out", type=Path, default=Path("results/bench/odom"))
    args = p.parse_args(argv)
    table = Table(title=f"Registration per sweep, {args.profile} profile, {args.seconds:.0f} s drives (CPU ms, one thread)")
    for column in ("world", "sweeps", "points", "kiss_icp p50", "service p50", "service / kiss_icp",
                   "ATE kiss_icp", "ATE service"):
        table.add_column(column, justify="right")
    for world in args.worlds.split(","):
        r = compare(*record(world, args.seconds, args.profile, args.out))
        print(world, {k: round(v, 3) for k, v in r.items()}, flush=True)  # a row as soon as it is measured
        table.add_row(world, str(r["sweeps"]), f"{r['points']:.0f}", f"{r['ref_ms']:.2f}", f"{r['node_ms']:.2f}",
                      f"{r['node_ms'] / r['ref_ms']:.2f}", f"{r['ref_ate']:.2f} %", f"{r['node_ate']:.2f} %")
    Console(width=160).print(table)
    return 0
