"""Pictures of a world for a person: a top-down class map and a camera frame triple from the spawn."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from schemas.classes import CLASS_ID, CLASSES, PALETTE
from sim_bridge.palette import palette_array
from sim_bridge.world import World
from sim_bridge.worlds import WORLDS
from sim_bridge.worlds.topdown import Raster, top_down

CAMERA_HEIGHT = 0.9  # m above the ground under the spawn
_LIGHT = np.array([0.4, 0.3, 0.87]) / np.linalg.norm([0.4, 0.3, 0.87])


def hillshade(z: np.ndarray, resolution: float) -> np.ndarray:
    """Lambert shade in [0.55, 1] of a height raster lit from the south-west-above."""
    filled = np.where(np.isfinite(z), z, np.nanmin(z) if np.isfinite(z).any() else 0.0)
    gx, gy = np.gradient(filled, resolution)
    normals = np.dstack([-gx, -gy, np.ones_like(gx)])
    normals /= np.linalg.norm(normals, axis=2, keepdims=True)
    return 0.55 + 0.45 * np.clip(normals @ _LIGHT, 0, 1)


def _elevation_tint(z: np.ndarray) -> np.ndarray:
    """Higher ground drawn lighter, 0.85-1.15, so plateaus and ramps show."""
    if not np.isfinite(z).any():
        return np.ones_like(z)
    lo, hi = np.nanpercentile(z, [2, 98])
    return np.where(np.isfinite(z), 0.85 + 0.3 * np.clip((z - lo) / max(hi - lo, 1e-6), 0, 1), 1.0)


def floor_plan(world: World, raster: Raster, band: tuple[float, float] = (0.15, 2.0)) -> np.ndarray:
    """Class raster as a robot would map it: structure above ``band`` over the local floor (roofs,
    lintels, ceilings; not tree crowns) is looked through, and steep faces standing within the band
    (walls, doors, trunks, rock sides) are drawn in, so doorways show as gaps and closed doors show."""
    import cv2
    from scipy import ndimage

    window = max(3, int(np.ceil(1.0 / raster.resolution)) | 1)
    floor = ndimage.minimum_filter(np.nan_to_num(raster.z, nan=np.inf), size=window)
    floor = np.where(np.isfinite(floor), floor, np.nan_to_num(raster.z, nan=0.0))
    above = (raster.z > floor + band[1]) & (raster.cls != CLASS_ID["vegetation"])
    plan = raster.cls.copy()
    if above.any():
        i, j = np.nonzero(above)
        xy = np.column_stack([raster.xs[i], raster.ys[j]])
        z, cls = world.surface_below(xy, floor[i, j] + band[1])
        plan[i, j] = np.where(np.isfinite(z), cls, plan[i, j])
    plan = plan.T.copy()  # rows = y, cols = x, for OpenCV
    tri = world.mesh.triangles
    ix = np.clip(
        np.round((tri[..., 0].mean(1) - raster.xs[0]) / raster.resolution).astype(int), 0, len(raster.xs) - 1
    )
    iy = np.clip(
        np.round((tri[..., 1].mean(1) - raster.ys[0]) / raster.resolution).astype(int), 0, len(raster.ys) - 1
    )
    local = floor[ix, iy]
    steep = np.abs(world.mesh.face_normals[:, 2]) < 0.5
    standing = steep & (tri[..., 2].min(1) < local + band[1]) & (tri[..., 2].max(1) > local + band[0])
    pixels = np.round(
        np.stack(
            [
                (tri[..., 0] - raster.xs[0]) / raster.resolution,
                (tri[..., 1] - raster.ys[0]) / raster.resolution,
            ],
            -1,
        )
    ).astype(np.int32)
    for cls in sorted(np.unique(world.face_class[standing]), key=lambda c: CLASSES[c] == "door"):
        chosen = standing & (world.face_class == cls)
        cv2.polylines(plan, list(pixels[chosen]), True, int(cls), thickness=1)
    return plan.T


def save_topdown(world: World, path: Path, raster: Raster | None = None) -> Raster:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch, Rectangle

    raster = raster or top_down(world)
    shade = hillshade(raster.z, raster.resolution) * _elevation_tint(raster.z)
    plan = floor_plan(world, raster)
    rgb = np.clip(palette_array()[plan].astype(float) / 255 * shade[..., None], 0, 1)
    extent = [raster.xs[0], raster.xs[-1], raster.ys[0], raster.ys[-1]]
    fig, ax = plt.subplots(figsize=(9, 8), dpi=110)
    ax.imshow(np.transpose(rgb, (1, 0, 2)), origin="lower", extent=extent, interpolation="nearest")
    x, y, yaw = world.spawn
    ax.plot(x, y, "o", color="magenta", markersize=7)
    ax.arrow(x, y, 4 * np.cos(yaw), 4 * np.sin(yaw), color="magenta", width=0.4)
    region = world.meta.get("region")
    if region:
        ax.add_patch(
            Rectangle(region[:2], region[2] - region[0], region[3] - region[1], fill=False, ls="--", ec="k")
        )
    present = [CLASSES[i] for i in np.unique(plan)]
    ax.legend(
        handles=[Patch(color=np.array(PALETTE[c]) / 255, label=c) for c in present],
        loc="upper left",
        bbox_to_anchor=(1.01, 1),
    )
    ax.set_title(f"{world.name} (seed {world.seed}): classes seen from above, spawn in magenta")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return raster


def spawn_pose(world: World) -> tuple[np.ndarray, float]:
    x, y, yaw = world.spawn
    z, _ = world.surface_below([[x, y]], _floor_probe(world, x, y))
    ground = float(z[0]) if np.isfinite(z[0]) else 0.0
    return np.array([x, y, ground + CAMERA_HEIGHT]), yaw


def _floor_probe(world: World, x: float, y: float) -> float:
    """Start height for the floor search: below any ceiling over (x, y)."""
    raster = top_down(world, resolution=1.0, bounds=[x - 0.5, y - 0.5, x + 0.5, y + 0.5])
    z = raster.z[0, 0]
    return float(z + 0.5) if np.isfinite(z) else float(world.bounds[1, 2] + 1.0)


def pinhole_frames(
    world: World,
    position,
    yaw: float,
    width: int = 320,
    height: int = 240,
    hfov_deg: float = 90.0,
    max_range: float = 60.0,
):
    """RGB (class colour, Lambert shading, distance haze), depth [m, 0 = no return], label ids."""
    f = width / 2 / np.tan(np.radians(hfov_deg) / 2)
    u, v = np.meshgrid(np.arange(width) + 0.5, np.arange(height) + 0.5)
    optical = np.stack([(u - width / 2) / f, (v - height / 2) / f, np.ones_like(u)], axis=-1).reshape(-1, 3)
    c, s = np.cos(yaw), np.sin(yaw)
    # optical (x right, y down, z forward) -> world for a level camera facing yaw
    rotation = np.array([[s, 0, c], [-c, 0, s], [0, -1, 0]])
    directions = optical @ rotation.T
    ranges, classes, faces = world.raycast(
        np.asarray(position, float)[None],
        directions / np.linalg.norm(directions, axis=1, keepdims=True),
        max_range,
    )
    hit = faces >= 0
    depth = np.zeros(len(ranges))
    depth[hit] = ranges[hit] / np.linalg.norm(directions[hit], axis=1)  # z-depth
    shade = np.ones(len(ranges))
    shade[hit] = 0.45 + 0.55 * np.abs(world.mesh.face_normals[faces[hit]] @ _LIGHT)
    haze = np.where(hit, np.clip(ranges / max_range, 0, 1) * 0.5, 0.0)
    sky = np.array(PALETTE["none"], float)
    rgb = palette_array()[classes] * shade[:, None] * (1 - haze[:, None]) + sky * haze[:, None]
    shape = (height, width)
    return (
        rgb.reshape(*shape, 3).astype(np.uint8),
        depth.reshape(shape).astype(np.float32),
        classes.reshape(shape),
    )


def camera_frames(world: World, width: int = 320, height: int = 240):
    """The simulator's camera (sim_bridge.sensors) on a vehicle at the spawn; the pinhole renderer
    above when that camera cannot be imported or fails (it is developed separately)."""
    position, yaw = spawn_pose(world)
    try:
        from sim_bridge.config import CameraSettings
        from sim_bridge.sensors import Camera, base_matrix

        camera = Camera(CameraSettings(width=width, height=height))
        pose = base_matrix(position[0], position[1], position[2] - CAMERA_HEIGHT, yaw)
        frame = camera.render(world, pose, rng=None)
        return frame.rgb, frame.depth, frame.labels
    except Exception as error:  # any failure there still leaves a picture to look at
        print(
            f"note: simulator camera unavailable ({type(error).__name__}: {error}); using the viewer's pinhole"
        )
        return pinhole_frames(world, position, yaw, width, height)


def save_camera(world: World, out: Path, stem: str) -> list[Path]:
    from matplotlib import colormaps

    rgb, depth, labels = camera_frames(world)
    finite = depth[depth > 0]
    scale = float(np.percentile(finite, 95)) if len(finite) else 1.0
    depth_rgb = (colormaps["turbo_r"](np.clip(depth / scale, 0, 1))[..., :3] * 255).astype(np.uint8)
    depth_rgb[depth == 0] = 0
    paths = [
        out / f"{stem}_rgb.png",
        out / f"{stem}_depth.png",
        out / f"{stem}_labels.png",
        out / f"{stem}_camera.png",
    ]
    label_rgb = palette_array()[labels]
    Image.fromarray(rgb).save(paths[0])
    Image.fromarray((depth * 1000).clip(0, 65535).astype(np.uint16)).save(paths[1])  # millimetres
    Image.fromarray(labels.astype(np.uint8)).save(paths[2])  # class ids
    Image.fromarray(np.hstack([rgb, depth_rgb, label_rgb])).save(paths[3])  # for a person to look at
    return paths


def view(world: World, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    stem = f"{world.name}_seed{world.seed}" if world.name in WORLDS else world.name
    topdown = out / f"{stem}_topdown.png"
    save_topdown(world, topdown)
    return [topdown, *save_camera(world, out, stem)]
