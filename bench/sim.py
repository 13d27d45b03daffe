"""``sge bench sim``: per world, the cost of one LiDAR scan, one RGB-D frame and one vehicle/navigation
step, the real-time factor they allow with LiDAR and camera at 5 Hz on one core, and a measured run.

Reference side by side: the same LiDAR scan through trimesh's ray API (the World's first raycast).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core: no BLAS thread pool (before numpy loads)

import argparse
import json
import time
from pathlib import Path

import numpy as np

from schemas import NavGoal, Vector3
from sim_bridge.config import SimConfig
from sim_bridge.metrics import reachable_cells, spawn_point
from sim_bridge.sensors import Camera, base_matrix
from sim_bridge.sim import Simulator

DEFAULT_WORLDS = ("box", "campus", "forest_trail", "mine", "indoor")


def _p50(samples: list[float]) -> float:
    return float(np.median(samples)) * 1e3


def _timed(fn, *args) -> float:
    """CPU seconds of the call: on a shared machine the wall clock also counts other processes' turns."""
    start = time.process_time()
    fn(*args)
    return time.process_time() - start


def _reference_scan(world, sim: Simulator, pose: np.ndarray) -> None:
    import trimesh

    if not hasattr(world, "_bench_reference"):
        world._bench_reference = trimesh.ray.ray_pyembree.RayMeshIntersector(world.mesh)
    world_T_lidar = pose @ sim.lidar.mount.matrix()
    dirs = sim.lidar.dirs.astype(np.float64) @ world_T_lidar[:3, :3].T
    origins = np.broadcast_to(world_T_lidar[:3, 3], dirs.shape)
    world._bench_reference.intersects_location(origins, dirs, multiple_hits=False)


def component_costs(sim: Simulator, poses: np.ndarray) -> dict[str, float]:
    world, rng = sim.world, np.random.default_rng(0)
    mats = [base_matrix(*p) for p in poses]
    sim.lidar.scan(world, mats[0], rng), sim.camera.render(world, mats[0], rng)  # build the BVH, warm caches
    lidar = [_timed(sim.lidar.scan, world, m, rng) for m in mats]
    reference = [_timed(_reference_scan, world, sim, m) for m in mats[: max(3, len(mats) // 3)]]
    camera = [_timed(sim.camera.render, world, m, rng) for m in mats]
    dense = Camera(sim.config.camera.model_copy(update={"sparse": False}))  # every pixel cast: the reference
    dense_camera = [_timed(dense.render, world, m, rng) for m in mats[: max(3, len(mats) // 3)]]
    scans = [sim.lidar.scan(world, m, rng).world for m in mats]
    grid_update = [_timed(sim.nav.add_scan, s, sim.vehicle.state) for s in scans]
    start = sim.vehicle.state
    replan = [_timed(sim.nav.grid.plan, (start.x, start.y), p[:2], 0.75) for p in poses]
    return {"lidar_ms": _p50(lidar), "lidar_trimesh_ms": _p50(reference), "camera_ms": _p50(camera),
            "camera_dense_ms": _p50(dense_camera),
            "grid_update_ms": _p50(grid_update), "replan_ms": _p50(replan)}


def _clocked(fn, into: list[float]):
    def wrapper(*args):
        start = time.process_time()
        out = fn(*args)
        into.append(time.process_time() - start)
        return out

    return wrapper


def measured_run(sim: Simulator, places: np.ndarray, seconds: float, rng: np.random.Generator) -> dict[str, float]:
    """Drive to random reachable goals for ``seconds`` of sim time: CPU per vehicle/navigation step and in all."""
    command_s, vehicle_s = [], []
    sim.nav.command = _clocked(sim.nav.command, command_s)
    sim.vehicle.step = _clocked(sim.vehicle.step, vehicle_s)
    goals, goal_id = 0, 0
    started, started_cpu = time.perf_counter(), time.process_time()
    while sim.time < seconds:
        if sim.nav.goal is None:
            st = sim.vehicle.state
            d = np.hypot(places[:, 0] - st.x, places[:, 1] - st.y)
            fits = np.nonzero((d > 6) & (d < 18))[0]
            pick = places[rng.choice(fits)] if len(fits) else places[0]
            goal_id += 1
            goals += 1
            sim.on_goal(NavGoal(goal_id=goal_id, position=Vector3(x=pick[0], y=pick[1], z=pick[2])))
        sim.step()
    wall, cpu = time.perf_counter() - started, time.process_time() - started_cpu
    step = np.add(command_s, vehicle_s)  # replanning (1 Hz) is in the tail, the p50 is the plain step
    return {"step_ms": _p50(step), "run_sim_s": sim.time, "run_wall_s": wall, "run_cpu_s": cpu,
            "wall_rtf": sim.time / wall, "cpu_rtf": sim.time / cpu, "goals": goals, "distance_m": sim.metrics.distance,
            "collisions": sim.vehicle.collisions, "nav_results": dict(sim.nav.results)}


def bench_world(name: str, seconds: float, n_poses: int, seed: int) -> dict:
    from sim_bridge.worlds import make_world

    t0 = time.perf_counter()
    world = make_world(name, seed)
    build_s = time.perf_counter() - t0
    config = SimConfig(world=name, seed=seed, explorable_volume=False, results_dir=f"results/bench/sim_{name}")
    sim = Simulator(config, world)
    places = reachable_cells(world, spawn_point(world), config.vehicle)
    rng = np.random.default_rng(seed)
    pick = places[rng.integers(0, len(places), n_poses)]
    poses = np.column_stack([pick, rng.uniform(-np.pi, np.pi, n_poses)])
    costs = component_costs(sim, poses)
    sim = Simulator(config, world)
    run = measured_run(sim, places, seconds, rng)
    c = config
    per_sim_second = (c.lidar.rate_hz * (costs["lidar_ms"] + costs["grid_update_ms"]) + c.camera.rate_hz * costs["camera_ms"]
                      + run["step_ms"] / c.physics_dt + costs["replan_ms"] / c.nav.replan_period_s)
    return {"world": name, "faces": len(world.mesh.faces), "build_s": build_s, "lidar_rays": sim.lidar.rays,
            **costs, **run, "budget_ms_per_sim_s": per_sim_second, "estimated_rtf": 1e3 / per_sim_second}


def _print(rows: list[dict]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="sim_bridge cost per world (p50 CPU ms, one thread)")
    columns = [("world", "world", "{}"), ("faces", "faces", "{:,}"), ("lidar ms", "lidar_ms", "{:.2f}"),
               ("trimesh ms", "lidar_trimesh_ms", "{:.2f}"), ("x", "lidar_speedup", "{:.1f}"),
               ("rgb-d ms", "camera_ms", "{:.2f}"), ("dense ms", "camera_dense_ms", "{:.2f}"), ("step ms", "step_ms", "{:.3f}"), ("map ms", "grid_update_ms", "{:.2f}"),
               ("replan ms", "replan_ms", "{:.2f}"), ("est. RTF", "estimated_rtf", "{:.1f}"), ("run RTF", "cpu_rtf", "{:.1f}"),
               ("wall RTF", "wall_rtf", "{:.1f}")]
    for title, *_ in columns:
        table.add_column(title, justify="right")
    for row in rows:
        row["lidar_speedup"] = row["lidar_trimesh_ms"] / row["lidar_ms"]
        table.add_row(*(fmt.format(row[key]) for _, key, fmt in columns))
    Console(width=200).print(table)
    print("lidar: ours (Embree direct) vs trimesh's ray API; rgb-d: sparse casting + plane fill vs every pixel cast;\n"
          "est. RTF = 1 s / (5 Hz x (lidar + map) + 5 Hz x rgb-d + 10 Hz x step + 1 Hz x replan), CPU time;\n"
          "run RTF = sim time / CPU time of a run to random goals (wall RTF: / wall time, includes waiting for a "
          "shared core); goal >= 10")


def main(argv: list[str] | None = None) -> int:
    import cv2

    cv2.setNumThreads(1)
    p = argparse.ArgumentParser(prog="sge bench sim", description=__doc__.splitlines()[0])
    p.add_argument("--worlds", nargs="+", default=list(DEFAULT_WORLDS))
    p.add_argument("--seconds", type=float, default=20.0, help="sim time of the measured run per world")
    p.add_argument("--poses", type=int, default=15, help="random drivable poses for the component costs")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("results/bench/sim.json"))
    args = p.parse_args(argv)
    rows = [bench_world(name, args.seconds, args.poses, args.seed) for name in args.worlds]
    _print(rows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=2))
    print(f"wrote {args.out}")
    return 0
