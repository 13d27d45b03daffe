"""Frames for the sampler benchmark: the simulator's when ``sim_bridge.dataset`` exists, else synthetic.

The synthetic frame is a forward camera 0.75 m above flat ground: sky and walls above the horizon,
ground with a trail, grass, mud puddles, rocks, tree trunks and a sign below it; depth from the
ground plane (objects at their own depth), a few holes (0 and NaN) as real sensors have.
"""

from __future__ import annotations

import cv2
import numpy as np

from schemas import CameraInfo, DepthImage, Header, LabelImage, Pose
from schemas.classes import CLASS_ID, CLASSES

CAMERA_HEIGHT = 0.75


def simulator_frames(n: int, width: int, height: int, seed: int, world: str = "campus"):
    """(labels, depth, camera) from the simulator, or None when it cannot render them here."""
    try:
        from sim_bridge.dataset import render_frames
        from sim_bridge.worlds import make_world
    except ImportError:
        return None
    frames = render_frames(make_world(world, seed), n, width, height, seed)
    return [(labels, depth, camera) for _rgb, depth, labels, camera in frames]


def synthetic_camera(width: int, height: int) -> CameraInfo:
    f = width / (2 * np.tan(np.radians(45)))  # 90 degree horizontal field of view
    return CameraInfo(width=width, height=height, fx=f, fy=f, cx=(width - 1) / 2, cy=(height - 1) / 2,
                      depth_min=0.1, depth_max=20.0, mount=Pose())


def synthetic_frame(width: int, height: int, rng: np.random.Generator, stamp: float = 0.0):
    camera = synthetic_camera(width, height)
    v = np.arange(height, dtype=np.float32)[:, None]
    below = np.maximum(v - camera.cy, 1e-3)
    ground_depth = np.broadcast_to(camera.fy * CAMERA_HEIGHT / below, (height, width)).copy()
    labels = np.full((height, width), CLASS_ID["ground"], np.uint8)
    horizon = int(camera.cy) + 1
    labels[:horizon] = CLASS_ID["none"]
    depth = np.where(np.arange(height)[:, None] >= horizon, ground_depth, np.inf).astype(np.float32)

    s = width / 640
    _trail(labels, horizon, width, height, rng)
    for name, count, size in (("grass", 6, 60), ("mud", 3, 35), ("rock", 5, 14)):
        for _ in range(count):
            centre = (int(rng.integers(0, width)), int(rng.integers(horizon + 5, height)))
            axes = (int(size * s * rng.uniform(0.5, 1.5)), int(size * s * rng.uniform(0.2, 0.6)))
            cv2.ellipse(labels, centre, axes, 0, 0, 360, CLASS_ID[name], -1)
    _vertical(labels, depth, "wall", rng.integers(0, width // 2), int(width * 0.3), horizon - int(80 * s), horizon,
              float(rng.uniform(12, 18)))
    for _ in range(4):
        u0 = int(rng.integers(0, width))
        bottom = int(rng.integers(horizon + 5, height))
        _vertical(labels, depth, "tree_trunk", u0, int(10 * s), int(bottom - 120 * s), bottom, float(ground_depth[bottom, 0]))
    bottom = int(rng.integers(horizon + 20, height))
    _vertical(labels, depth, "sign", int(rng.integers(0, width)), int(12 * s), int(bottom - 30 * s), int(bottom - 10 * s),
              float(ground_depth[bottom, 0]))

    holes = rng.random((height, width)) < 0.01
    depth[holes] = np.where(rng.random(holes.sum()) < 0.5, 0.0, np.nan)
    return (
        LabelImage(header=Header(stamp=stamp, frame_id="camera"), data=labels, classes=list(CLASSES)),
        DepthImage(header=Header(stamp=stamp, frame_id="camera"), data=depth),
        camera,
    )


def _trail(labels: np.ndarray, horizon: int, width: int, height: int, rng: np.random.Generator) -> None:
    top = (int(width * rng.uniform(0.3, 0.7)), horizon)
    bottom = int(width * rng.uniform(0.3, 0.7))
    half = int(width * 0.12)
    poly = np.array([[top[0] - 3, top[1]], [top[0] + 3, top[1]], [bottom + half, height], [bottom - half, height]])
    cv2.fillConvexPoly(labels, poly.astype(np.int32), CLASS_ID["trail"])


def _vertical(labels, depth, name, u0, w, v0, v1, z) -> None:
    u0, v0 = max(int(u0), 0), max(int(v0), 0)
    labels[v0:v1, u0 : u0 + w] = CLASS_ID[name]
    depth[v0:v1, u0 : u0 + w] = z


def frames(n: int, width: int, height: int, seed: int = 0):
    """(source, [(LabelImage, DepthImage, CameraInfo)]): the simulator's frames when available."""
    sim = simulator_frames(n, width, height, seed)
    if sim is not None:
        return "simulator", sim
    rng = np.random.default_rng(seed)
    return "synthetic", [synthetic_frame(width, height, rng, stamp=0.1 * i) for i in range(n)]
