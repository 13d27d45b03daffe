"""``sge bench sampler``: ms per frame of U + P + sampling, ours against the plain reference.

Ours is ``Sampler.select`` (what the node runs per frame: eq. (1), the normalisation of eq. (2) and
m draws); the reference is tests/sampler/reference.py (Dijkstra distances, float64 formula) plus
``rng.choice(p=P)``. Same frames for both, on one core: the numba kernels are serial and OpenCV runs
one thread unless --threads says otherwise. Warm-up calls (JIT or cache load) are not timed.
Frames come from the simulator (``sim_bridge.dataset.render_frames``, several worlds) when it is
importable, else from the synthetic generator below; the table and the JSON say which.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import time
from pathlib import Path

import cv2
import numba
import numpy as np
from rich.console import Console
from rich.table import Table

from schemas import CameraInfo, Pose
from schemas.classes import CLASS_ID, CLASSES
from services.sampler import kernels
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler, depth_range
from services.sampler.utility import LABEL_IDS, fixed_point

WORLDS = ("campus", "forest_trail", "mine", "indoor")
REFERENCE = Path(__file__).resolve().parents[1] / "tests" / "sampler" / "reference.py"
COLUMNS = [  # header, key, format
    ("size", "size", "{}"), ("ours p50", "ours_p50_ms", "{:.2f}"), ("ours p95", "ours_p95_ms", "{:.2f}"),
    ("ours CPU p50", "ours_cpu_p50_ms", "{:.2f}"), ("ours CPU p95", "ours_cpu_p95_ms", "{:.2f}"),
    ("U only p50", "utility_only_p50_ms", "{:.2f}"), ("uniform p50", "uniform_p50_ms", "{:.2f}"),
    ("ref p50", "reference_p50_ms", "{:.1f}"), ("ref p95", "reference_p95_ms", "{:.1f}"),
    ("ref/ours", "ratio_p50", "{:.0f}x"), ("max |dU|", "max_abs_dU", "{:.1e}"), ("max |dP|", "max_abs_dP", "{:.1e}"),
    ("max U", "max_U", "{:.0f}"), ("DT/frame", "distance_transforms_per_frame", "{:.1f}"),
    ("ms/full DT", "ms_per_distance_transform_p50", "{:.2f}"),
]


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge bench sampler", description=__doc__.splitlines()[0])
    p.add_argument("--sizes", nargs="+", default=["640x480", "320x240"])
    p.add_argument("--frames", type=int, default=16, help="frames per size (split over the worlds)")
    p.add_argument("--repeats", type=int, default=10, help="timed runs of ours per frame")
    p.add_argument("--reference-frames", type=int, default=8, help="frames the (slow) reference runs on")
    p.add_argument("--threads", type=int, default=1, help="cv2.setNumThreads (1: the one-core number)")
    p.add_argument("--synthetic", action="store_true", help="skip the simulator, use synthetic frames")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("results/bench/sampler.json"))
    return p.parse_args(argv)


def load_reference():
    """The oracle lives with the tests (not an installed package): load it from its file."""
    spec = importlib.util.spec_from_file_location("sampler_reference", REFERENCE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


reference = load_reference()


def simulator_frames(n: int, width: int, height: int, seed: int):
    try:
        from sim_bridge.dataset import render_frames
        from sim_bridge.worlds import make_world
    except ImportError:
        return None
    frames = []
    for i, name in enumerate(WORLDS):
        count = n // len(WORLDS) + (i < n % len(WORLDS))
        if count:
            frames += [(lab, dep, cam) for _, dep, lab, cam in render_frames(make_world(name, seed), count, width, height, seed)]
    return frames


def synthetic_frame(width: int, height: int, rng: np.random.Generator):
    """A camera 0.75 m above flat ground: trail, grass, mud, rocks below the horizon, a wall, trunks, a sign."""
    f = width / 2  # 90 degree field of view
    camera = CameraInfo(width=width, height=height, fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2, mount=Pose())
    horizon, s = height // 2 + 1, width / 640
    rows = np.arange(height, dtype=np.float32)[:, None]
    ground = np.broadcast_to(f * 0.75 / np.maximum(rows - camera.cy, 1e-3), (height, width))
    depth = np.where(rows >= horizon, ground, 0.0).astype(np.float32)
    labels = np.full((height, width), CLASS_ID["ground"], np.uint8)
    labels[:horizon] = CLASS_ID["none"]
    top, bottom = int(width * rng.uniform(0.3, 0.7)), int(width * rng.uniform(0.3, 0.7))
    trail = [[top - 3, horizon], [top + 3, horizon], [bottom + width // 8, height], [bottom - width // 8, height]]
    cv2.fillConvexPoly(labels, np.array(trail, np.int32), CLASS_ID["trail"])
    for name, count, size in (("grass", 6, 60), ("mud", 3, 35), ("rock", 5, 14)):
        for _ in range(count):
            centre = (int(rng.integers(0, width)), int(rng.integers(horizon + 5, height)))
            axes = (int(size * s * rng.uniform(0.5, 1.5)), int(size * s * rng.uniform(0.2, 0.6)))
            cv2.ellipse(labels, centre, axes, 0, 0, 360, CLASS_ID[name], -1)
    for name, u0, w, v0, v1 in [("wall", int(rng.integers(0, width // 2)), width // 3, horizon - int(80 * s), horizon)] + [
        ("tree_trunk", int(rng.integers(0, width)), int(10 * s), b - int(120 * s), b)
        for b in rng.integers(horizon + 5, height, 4).tolist()
    ] + [("sign", int(rng.integers(0, width)), int(12 * s), horizon + int(10 * s), horizon + int(30 * s))]:
        labels[max(v0, 0) : v1, u0 : u0 + w] = CLASS_ID[name]
        depth[max(v0, 0) : v1, u0 : u0 + w] = ground[min(v1, height - 1), 0] if v1 > horizon else 15.0
    holes = rng.random((height, width)) < 0.01
    depth[holes] = rng.choice([0.0, np.nan], int(holes.sum()))
    return labels, depth, camera


def frames(n: int, width: int, height: int, seed: int, synthetic: bool):
    sim = None if synthetic else simulator_frames(n, width, height, seed)
    if sim is not None:
        return "simulator (" + ", ".join(WORLDS) + ")", [(lab.data, dep.data, lab.classes, cam) for lab, dep, cam in sim]
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        labels, depth, camera = synthetic_frame(width, height, rng)
        out.append((labels, depth, list(CLASSES), camera))
    return "synthetic (bench/sampler.py)", out


def timed(fn, *args) -> tuple[float, object]:
    start = time.perf_counter()
    result = fn(*args)
    return (time.perf_counter() - start) * 1e3, result


def cpu_timed(fn, *args) -> tuple[float, float]:
    """(wall ms, this thread's CPU ms): on a shared machine the CPU time leaves out the time the
    thread waited for a core (OpenCV runs on the calling thread with one thread)."""
    wall, cpu = time.perf_counter(), time.thread_time()
    fn(*args)
    return (time.perf_counter() - wall) * 1e3, (time.thread_time() - cpu) * 1e3


def reference_select(labels, depth, classes, config: SamplerConfig, camera, rng: np.random.Generator):
    """The plain path: reference U, P = U / sum U, then numpy's weighted choice."""
    U = reference.utility(labels, depth, classes, config, depth_range(config, camera))
    P = reference.probability(U)
    positive = int(np.count_nonzero(P))
    pixels = rng.choice(P.size, min(config.m, positive), replace=False, p=P.ravel()) if positive else []
    return U, P, pixels


def transforms_per_frame(sampler: Sampler, labels, classes) -> int:
    table = sampler.table(classes)
    groups = [ids for ids, c_b in table.obstacles if c_b != 0] + ([table.interest_ids] if table.interest_ids else [])
    seen = np.bincount(labels.ravel(), minlength=LABEL_IDS) > 0
    return sum(bool(seen[list(ids)].any()) for ids in groups)


def bench_size(width: int, height: int, args: argparse.Namespace) -> dict:
    source, data = frames(args.frames, width, height, args.seed, args.synthetic)
    config = SamplerConfig(seed=args.seed)
    sampler = Sampler(config)
    for labels, depth, classes, camera in data[:2]:  # warm up (numba JIT or cache, role tables, buffers)
        sampler.select(labels, depth, classes, camera)
    ours, ours_cpu, u_only, uniform = [], [], [], []
    uniform_sampler = Sampler(config.updated({"mode": "uniform"}))
    for _ in range(args.repeats):
        for labels, depth, classes, camera in data:
            wall, cpu = cpu_timed(sampler.select, labels, depth, classes, camera)
            ours.append(wall)
            ours_cpu.append(cpu)
            u_only.append(timed(sampler.utility_map, labels, depth, classes, camera)[0])
            uniform.append(timed(uniform_sampler.select, labels, depth, classes, camera)[0])
    # One class's sweeps and scans over the full image (the cost hardly depends on the content).
    _, axial, diagonal = fixed_point(height, width, config.distance_metric)
    dist, ids = np.empty((height + 2, width + 2), np.int32), data[0][0].ravel()[:1].copy()
    dt_ms = [timed(kernels.chamfer, dist, data[0][0], ids, axial, diagonal)[0] for _ in range(21)][1:]

    ref_ms, du, dp = [], 0.0, 0.0
    reference.grid_graph(height, width, reference.STEPS[config.distance_metric])  # depends on the shape and steps
    rng = np.random.default_rng(args.seed)
    for labels, depth, classes, camera in data[: args.reference_frames]:
        ms, (U_ref, P_ref, _) = timed(reference_select, labels, depth, classes, config, camera, rng)
        ref_ms.append(ms)
        selection = sampler.select(labels, depth, classes, camera)
        du = max(du, float(np.abs(selection.U - U_ref).max()))
        dp = max(dp, float(np.abs(selection.P - P_ref).max()))
    p = lambda xs, q: float(np.percentile(xs, q))  # noqa: E731
    return {
        "size": f"{width}x{height}", "source": source, "frames": len(data), "reference_frames": len(ref_ms),
        "ours_p50_ms": p(ours, 50), "ours_p95_ms": p(ours, 95),
        "ours_cpu_p50_ms": p(ours_cpu, 50), "ours_cpu_p95_ms": p(ours_cpu, 95), "utility_only_p50_ms": p(u_only, 50),
        "uniform_p50_ms": p(uniform, 50), "reference_p50_ms": p(ref_ms, 50), "reference_p95_ms": p(ref_ms, 95),
        "ratio_p50": p(ref_ms, 50) / p(ours, 50), "max_abs_dU": du, "max_abs_dP": dp,
        "distance_transforms_per_frame": float(np.mean([transforms_per_frame(sampler, d[0], d[2]) for d in data])),
        "ms_per_distance_transform_p50": p(dt_ms, 50),
        "max_U": float(max(sampler.utility_map(*d).max() for d in data)),
    }


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    cv2.setNumThreads(args.threads)
    load_before = os.getloadavg()
    rows = [bench_size(*map(int, size.split("x")), args) for size in args.sizes]
    env = {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(), "cv2": cv2.__version__, "numba": numba.__version__,
           "cv2_threads": cv2.getNumThreads(), "loadavg_before": load_before, "loadavg_after": os.getloadavg()}

    table = Table(title=f"sampler: U + P + {SamplerConfig().m} samples per frame, ms (OpenCV threads {env['cv2_threads']})")
    for header, _, _ in COLUMNS:
        table.add_column(header, justify="right")
    for r in rows:
        table.add_row(*(fmt.format(r[key]) for _, key, fmt in COLUMNS))
    console = Console(width=200)
    console.print(table)
    console.print(f"frames: {rows[0]['source']}; load average before/after {load_before} / {env['loadavg_after']}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"rows": rows, "env": env, "args": vars(args) | {"out": str(args.out)}}, indent=2))
    console.print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(__import__("sys").argv[1:]))
