"""``sge sim dataset``: RGB, label and depth images at random drivable poses, for training segmentation.

Layout under --out: rgb/NNNNN.png, labels/NNNNN.png (class ids, names in camera_info.json),
depth/NNNNN.png (uint16, millimetres, 0 = no return) and depth/NNNNN.npy (float32 metres),
camera_info.json (intrinsics, mount, class table), poses.csv, train.txt / val.txt (80/20).
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import cv2
import numpy as np

from schemas import CameraInfo, DepthImage, Header, LabelImage, RgbImage
from schemas.classes import CLASSES
from sim_bridge.config import CameraSettings, VehicleSettings
from sim_bridge.metrics import reachable_cells, spawn_point
from sim_bridge.sensors import Camera, base_matrix
from sim_bridge.world import World

Frame = tuple[RgbImage, DepthImage, LabelImage, CameraInfo]


def sample_poses(world: World, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 4) x, y, z, yaw: places the vehicle can reach from the spawn, jittered within their cell."""
    places = reachable_cells(world, spawn_point(world), VehicleSettings())
    pick = places[rng.integers(0, len(places), n)]
    xy = pick[:, :2] + rng.uniform(-0.2, 0.2, (n, 2))
    z, _ = world.surface_below(xy, pick[:, 2] + 0.3)
    z = np.where(np.isfinite(z), z, pick[:, 2])
    return np.column_stack([xy, z, rng.uniform(-np.pi, np.pi, n)])


def camera_info(camera: Camera, header: Header) -> CameraInfo:
    s = camera.settings
    return CameraInfo(header=header, width=s.width, height=s.height, fx=camera.fx, fy=camera.fy, cx=camera.cx,
                      cy=camera.cy, depth_min=s.depth_min, depth_max=s.depth_max, mount=camera.mount)


def render_at(world: World, poses: np.ndarray, camera: Camera, rng: np.random.Generator) -> list[Frame]:
    frames = []
    for i, (x, y, z, yaw) in enumerate(poses):
        frame = camera.render(world, base_matrix(x, y, z, yaw), rng)
        header = Header(stamp=float(i), frame_id="camera", seq=i)  # stamp: frame index (no clock here)
        frames.append((
            RgbImage(header=header, data=frame.rgb),
            DepthImage(header=header, data=frame.depth),
            LabelImage(header=header, data=frame.labels, classes=list(CLASSES)),
            camera_info(camera, header),
        ))
    return frames


def render_frames(world: World, n: int, width: int = 320, height: int = 240, seed: int = 0) -> list[Frame]:
    """n frames of the simulator's camera (noise included) at random drivable poses."""
    rng = np.random.default_rng(seed)
    camera = Camera(CameraSettings(width=width, height=height))
    return render_at(world, sample_poses(world, n, rng), camera, rng)


def write(out: Path, world: World, poses: np.ndarray, camera: Camera, rng: np.random.Generator,
          val_share: float) -> np.ndarray:
    """Render and write frame by frame (1,500 frames would not fit in memory); returns pixels per class."""
    for sub in ("rgb", "labels", "depth"):
        (out / sub).mkdir(parents=True, exist_ok=True)
    names = [f"{i:05d}" for i in range(len(poses))]
    counts = np.zeros(len(CLASSES), np.int64)
    for name, pose in zip(names, poses, strict=True):
        rgb, depth, labels, info = render_at(world, pose[None], camera, rng)[0]
        cv2.imwrite(str(out / "rgb" / f"{name}.png"), np.ascontiguousarray(rgb.data[:, :, ::-1]))
        cv2.imwrite(str(out / "labels" / f"{name}.png"), labels.data)
        mm = np.clip(np.round(depth.data * 1000.0), 0, 65535).astype(np.uint16)
        cv2.imwrite(str(out / "depth" / f"{name}.png"), mm)
        np.save(out / "depth" / f"{name}.npy", depth.data)
        counts += np.bincount(labels.data.ravel(), minlength=len(CLASSES))
    meta = info.model_dump(mode="json", exclude={"header"}) | {"classes": list(CLASSES), "world": world.name}
    (out / "camera_info.json").write_text(json.dumps(meta, indent=2))
    with open(out / "poses.csv", "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(("frame", "x", "y", "z", "yaw"))
        writer.writerows((name, *np.round(p, 4).tolist()) for name, p in zip(names, poses, strict=True))
    order = rng.permutation(len(names))
    n_val = int(round(val_share * len(names)))
    (out / "val.txt").write_text("".join(f"{names[i]}\n" for i in sorted(order[:n_val])))
    (out / "train.txt").write_text("".join(f"{names[i]}\n" for i in sorted(order[n_val:])))
    return counts


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sge sim dataset", description=__doc__.splitlines()[0])
    p.add_argument("--world", default="campus", help="generator name or mesh file path")
    p.add_argument("--frames", type=int, default=1500)
    p.add_argument("--out", type=Path, default=Path("results/dataset"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--hfov", type=float, default=90.0, help="horizontal field of view, degrees")
    p.add_argument("--val-share", type=float, default=0.2)
    args = p.parse_args(argv)
    if args.frames <= 0 or args.width <= 0 or args.height <= 0:
        print("sge sim dataset: --frames, --width and --height must be positive")
        return 2
    from sim_bridge.worlds import load_world

    try:
        world = load_world(args.world, seed=args.seed)
    except ValueError as e:
        print(f"sge sim dataset: {e}")
        return 2
    started = time.perf_counter()
    rng = np.random.default_rng(args.seed)
    camera = Camera(CameraSettings(width=args.width, height=args.height, hfov_deg=args.hfov))
    poses = sample_poses(world, args.frames, rng)
    counts = write(args.out, world, poses, camera, rng, args.val_share)
    share = ", ".join(f"{CLASSES[i]} {100 * c / counts.sum():.1f}%" for i, c in enumerate(counts) if c)
    print(f"{args.frames} frames of {world.name} ({args.width}x{args.height}) in {time.perf_counter() - started:.1f} s "
          f"-> {args.out}\npixels: {share}")
    return 0
