"""``sge odom eval``: KISS-ICP odometry against ground truth, on a simulated mission or KITTI-format scans.

World mode drives a mission with ground-truth odometry in memory and feeds its sweeps and wheel
odometry to a second, KISS-ICP odometry service on its own in-memory bus (the estimate does not
steer: the path is the same with and without each option). Scans mode reads a folder of KITTI ``.bin``
sweeps (x, y, z, intensity float32) in order at 10 Hz, per-point times from each point's azimuth."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

import numpy as np

from app.mission.config import MissionConfig
from app.mission.memory import run_in_memory
from app.mission.variants import KISS_SENSORS, PROFILES
from app.odom.trajectory import errors, plot
from schemas import Message, PoseStamped
from schemas.keys import LIDAR, ODOM, POSE_GT, WHEEL_ODOM, Topic
from services.odometry.config import OdometryConfig
from services.odometry.core import BadSweep
from services.odometry.lidar_odometry import LidarOdometry
from services.odometry.node import OdometryNode
from sge.bus import MemoryHub
from sge.pose_buffer import PoseBuffer, StalePose
from sge.settings import deep_merge

KITTI_PERIOD_S = 0.1
TRUTH_TOLERANCE_S = 0.01


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge odom eval", description=__doc__.split("\n\n")[0])
    p.add_argument("--world", help="a world generator or mesh file (with --seed, --seconds)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seconds", type=float, default=600.0, help="sim time of the mission")
    p.add_argument("--profile", choices=["full", "fast", "vlp16"], default="full")
    p.add_argument("--scans", type=Path, help="a folder of KITTI-format .bin sweeps, in name order")
    p.add_argument("--poses", type=Path, help="KITTI poses file for --scans (3 x 4 per line, any sensor's frame)")
    p.add_argument("--sensor-height", type=float,
                   help="--scans: the sensor's height above the ground (m), so that the ground is left out of "
                        "registration as in the service; not given: every point is registered")
    p.add_argument("--no-deskew", action="store_true", help="register the sweeps as they are")
    p.add_argument("--no-wheel-prior", action="store_true", help="kiss_icp's constant velocity as the prior")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="an odometry setting, e.g. ground_clearance_m=null or kiss.voxel_size=0.5")
    p.add_argument("--out", type=Path, default=Path("results/odom"), help="results folder")
    args = p.parse_args(argv)
    if (args.world is None) == (args.scans is None):
        p.error("give --world (a simulated mission) or --scans (a folder of .bin sweeps)")
    if args.poses and not args.scans:
        p.error("--poses goes with --scans")
    return args


def odometry_config(args: argparse.Namespace) -> OdometryConfig:
    import yaml

    values: dict = {"source": "kiss_icp", "wheel_prior": not args.no_wheel_prior, "kiss": {"deskew": not args.no_deskew}}
    for item in args.set:
        key, _, text = item.partition("=")
        *parents, leaf = key.split(".")
        node = values
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = yaml.safe_load(text)
    return OdometryConfig(**values)


def drive(world: str, seed: int, seconds: float, profile: str, out: Path,
          listen: list[tuple[Topic, Callable[[Message], None]]]) -> None:
    """A mission with ground-truth odometry and the sensor of a KISS-ICP mission (distorted sweeps at
    10 Hz; another profile keeps its own columns and rate), heard by ``listen``."""
    lidar = PROFILES[profile].get("sim_bridge", {}).get("lidar", {})
    mission = MissionConfig(world=world, seed=seed, budget_s=seconds, profile=profile, results_dir=out,
                            overrides=deep_merge(KISS_SENSORS, {"sim_bridge": {"lidar": lidar}}))
    run_in_memory(mission, listen=listen)


def evaluate_world(args: argparse.Namespace, config: OdometryConfig) -> tuple[np.ndarray, np.ndarray, float]:
    hub = MemoryHub()
    node = OdometryNode(hub.bus(), config)
    estimates: dict[float, np.ndarray] = {}
    hub.bus().subscribe(ODOM, lambda m: estimates.__setitem__(round(m.stamp, 6), m.pose.matrix()))
    truth = PoseBuffer(100_000)
    feed = hub.bus()

    def forward(topic):
        def handler(msg):
            feed.publish(topic, msg)
            hub.drain()
        return handler

    def on_truth(msg: PoseStamped) -> None:
        truth.add(msg.stamp, msg.pose)

    drive(args.world, args.seed, args.seconds, args.profile, args.out / "mission",
          [(LIDAR, forward(LIDAR)), (WHEEL_ODOM, forward(WHEEL_ODOM)), (POSE_GT, on_truth)])
    pairs = []
    for t in sorted(estimates):
        try:  # a sweep ends a column before a physics step: the nearest pose is < 1 mm away
            pairs.append((estimates[t], truth.at(t, TRUTH_TOLERANCE_S).matrix()))
        except StalePose:
            continue
    timing = node.timings.summary().get("register")
    return (np.array([e for e, _ in pairs]), np.array([g for _, g in pairs]),
            timing.p50_ms if timing else float("nan"))


def read_bin(path: Path) -> np.ndarray:
    raw = np.fromfile(path, dtype=np.float32)
    if raw.size == 0 or raw.size % 4:
        raise ValueError(f"{path}: {raw.size} floats, not x, y, z, intensity rows")
    return raw.reshape(-1, 4)[:, :3]


def azimuth_times(xyz: np.ndarray) -> np.ndarray:
    """A spinning sensor's firing time from each point's azimuth (counter-clockwise from +x over one turn)."""
    return (np.mod(np.arctan2(xyz[:, 1], xyz[:, 0]), 2 * np.pi) / (2 * np.pi) * KITTI_PERIOD_S).astype(np.float32)


def read_poses(path: Path) -> np.ndarray:
    rows = np.loadtxt(path, ndmin=2)
    if rows.shape[1] != 12:
        raise ValueError(f"{path}: {rows.shape[1]} numbers a line, a KITTI pose has 12 (3 x 4)")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows.reshape(-1, 3, 4)
    return poses


def evaluate_scans(args: argparse.Namespace, config: OdometryConfig) -> tuple[np.ndarray, np.ndarray | None, float]:
    import time

    files = sorted(args.scans.glob("*.bin"))
    if not files:
        raise ValueError(f"{args.scans}: no .bin sweeps")
    sensor = np.eye(4)
    if args.sensor_height is None:
        config = config.model_copy(update={"ground_clearance_m": None})
    else:
        sensor[2, 3] = args.sensor_height
    odometry = LidarOdometry(config.model_copy(update={"wheel_prior": False}))
    poses, used, ms = [], [], []
    for i, f in enumerate(files):
        xyz = read_bin(f)
        try:
            start = time.perf_counter()
            estimate = odometry.register(i * KITTI_PERIOD_S, xyz, azimuth_times(xyz), sensor)
            ms.append((time.perf_counter() - start) * 1e3)
        except BadSweep as e:
            print(f"{f.name}: dropped ({e.reason}): {e}")
            continue
        poses.append(estimate.odom_T_base @ sensor)
        used.append(i)
    truth = None
    if args.poses:
        truth = read_poses(args.poses)
        if len(truth) != len(files):
            raise ValueError(f"{args.poses}: {len(truth)} poses for {len(files)} sweeps")
        truth = truth[used]
    return np.array(poses), truth, float(np.median(ms))


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    try:
        config = odometry_config(args)
        if args.world:
            est, gt, ms = evaluate_world(args, config)
            title = f"{args.world} seed {args.seed}, {args.seconds:.0f} s"
        else:
            est, gt, ms = evaluate_scans(args, config)
            title = str(args.scans)
    except (ValueError, OSError) as e:
        print(f"sge odom eval: {e}")
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    np.save(args.out / "estimate.npy", est)
    if gt is None:
        print(f"{len(est)} sweeps registered, no --poses to compare with")
        print(f"ate_rmse_pct=nan drift_pct=nan rte_pct=nan ms_p50={ms:.2f}")
        return 0
    result = errors(est, gt, other_frame=args.scans is not None)
    plot(args.out / "trajectory.png", est, gt, result, title)
    scores = {"distance_m": result.distance, "ate_rmse_pct": result.ate_rmse_pct, "drift_pct": result.drift_pct,
              "rte_pct": result.rte_pct, "rte_lengths_m": list(result.lengths), "ms_p50": ms, "poses": len(est)}
    (args.out / "scores.json").write_text(json.dumps(scores, indent=2))
    print(f"{len(est)} poses over {result.distance:.1f} m; RTE over {', '.join(map(str, result.lengths))} m "
          f"segments; {args.out / 'trajectory.png'}")
    print(result.line(ms))
    return 0
