"""Benchmark metrics as the CMU exploration environment defines them, and the world's explorable volume.

Explored volume: 0.5 m voxels that ever held a LiDAR return (world frame) × 0.125 m³. Distance: summed
over steps of at least 0.2 m. Time: from the first 0.2 m of motion. Turning: the heading's changes
summed over every step, turns in place included (a path that doubles back turns a lot). Explorable
volume (ground truth): the voxels a scan hits from every vehicle-reachable place of a 0.5 m grid (by
default; noise-free rays, counting each voxel its return could fall into within ±3 σ of noise), so
that it bounds every run.
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from numba import njit

from schemas import Header, SimMetrics
from schemas.classes import CLASSES
from schemas.geometry import wrap_angle
from schemas.voxels import pack, unpack
from sim_bridge.config import LidarSettings, VehicleSettings
from sim_bridge.sensors import Lidar, base_matrix
from sim_bridge.vehicle import ground_at_spawn, probe_moves
from sim_bridge.world import World

VOXEL = 0.5
MIN_STEP = 0.2
TRAJECTORY_FIELDS = ("t", "x", "y", "z", "yaw", "v", "class")
EXPLORED_FILE = "explored_columns.npz"
log = logging.getLogger("sge.sim_bridge.metrics")


def voxel_keys(points: np.ndarray, voxel: float = VOXEL) -> np.ndarray:
    """Unique int64 keys of the voxels holding the points (21 bits per axis, ±500 km at 0.5 m)."""
    return np.unique(pack(np.floor(np.asarray(points, float) / voxel)))


class VoxelSet:
    """Voxels ever hit: a dense bit grid over the world's bounds when it fits, else a set of keys.
    Both index a point by floor(p / voxel), so they count the same voxels."""

    MAX_DENSE = 64_000_000

    def __init__(self, bounds: np.ndarray | None = None, voxel: float = VOXEL):
        self.voxel = voxel
        self.keys: set[int] = set()
        self.grid: np.ndarray | None = None
        self.added: list[tuple[np.ndarray, list[int]]] | None = None  # kept once take_added is called
        if bounds is not None:
            self.lo = np.floor(np.asarray(bounds[0], float) / voxel).astype(np.int64) - 2
            shape = np.floor(np.asarray(bounds[1], float) / voxel).astype(np.int64) + 3 - self.lo
            if np.prod(shape) <= self.MAX_DENSE:
                self.grid = np.zeros(shape, bool)

    def add(self, points: np.ndarray) -> None:
        if not len(points):
            return
        cells, outside = np.zeros(0, np.int64), points
        if self.grid is not None:
            points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
            cells, beyond = _mark(points, self.voxel, self.lo, self.grid)
            outside = points[beyond]  # returns beyond the bounds (noise at the edge) are kept as keys
        keys = voxel_keys(outside, self.voxel).tolist() if len(outside) else []
        if self.added is not None:
            self.added.append((cells, [k for k in keys if k not in self.keys]))
        self.keys.update(keys)

    def take_added(self) -> tuple[np.ndarray, np.ndarray]:
        """Grid cells (flat indices) and keys newly hit since the last call; the first call starts keeping them."""
        added, self.added = self.added or [], []
        cells = np.concatenate([np.zeros(0, np.int64)] + [c for c, _ in added])
        return cells, np.array([k for _, keys in added for k in keys], np.int64)

    def put(self, cells: np.ndarray, keys: np.ndarray) -> None:
        """Mark grid cells (flat indices) and keys as hit: what take_added gave, back."""
        if self.grid is not None:
            self.grid.reshape(-1)[cells] = True
        self.keys.update(keys.tolist())

    def __len__(self) -> int:
        return len(self.keys) + (int(np.count_nonzero(self.grid)) if self.grid is not None else 0)

    def columns(self) -> tuple[np.ndarray, np.ndarray]:
        """The (i, j) voxel columns seen from above, (M, 2) int64, and how many voxels each holds."""
        ij, weight = [np.zeros((0, 2), np.int64)], [np.zeros(0, np.int64)]
        if self.grid is not None:
            counts = np.count_nonzero(self.grid, axis=2)
            filled = np.argwhere(counts)
            ij.append(filled + self.lo[:2])
            weight.append(counts[tuple(filled.T)])
        if self.keys:
            keys = np.fromiter(self.keys, np.int64, len(self.keys))
            ij.append(unpack(keys)[:, :2])
            weight.append(np.ones(len(keys), np.int64))
        columns, inverse = np.unique(np.concatenate(ij), axis=0, return_inverse=True)
        return columns, np.bincount(inverse.ravel(), weights=np.concatenate(weight), minlength=len(columns)).astype(np.int64)


@njit(cache=True, nogil=True)
def _mark(points, voxel, lo, grid):
    """Sets the voxel of every point inside the grid; returns the flat indices of the voxels newly set
    and the indices of the points outside."""
    outside, new = np.empty(len(points), np.int64), np.empty(len(points), np.int64)
    count = added = 0
    nj, nk = grid.shape[1], grid.shape[2]
    for p in range(len(points)):
        i = np.int64(np.floor(points[p, 0] / voxel)) - lo[0]
        j = np.int64(np.floor(points[p, 1] / voxel)) - lo[1]
        k = np.int64(np.floor(points[p, 2] / voxel)) - lo[2]
        if 0 <= i < grid.shape[0] and 0 <= j < nj and 0 <= k < nk:
            if not grid[i, j, k]:
                grid[i, j, k] = True
                new[added] = (i * nj + j) * nk + k
                added += 1
        else:
            outside[count] = p
            count += 1
    return new[:added], outside[:count]


class MetricsTracker:
    def __init__(self, world: str, explorable_volume: float = 0.0, bounds: np.ndarray | None = None):
        self.world = world
        self.explorable_volume = explorable_volume
        self.voxels = VoxelSet(bounds)
        self.distance = 0.0
        self.class_distance = np.zeros(len(CLASSES))
        self.first_motion: float | None = None
        self.last_point: np.ndarray | None = None
        self.turning = 0.0  # rad
        self.trajectory: list[tuple] = []

    def add_returns(self, points_world: np.ndarray) -> None:
        self.voxels.add(points_world)

    def on_pose(self, t: float, xyz, yaw: float, v: float, cls: int) -> None:
        p = np.asarray(xyz, float)
        if self.trajectory:  # the previous row's yaw
            self.turning += abs(float(wrap_angle(yaw - self.trajectory[-1][4])))
        self.trajectory.append((t, *p.tolist(), yaw, v, CLASSES[cls]))
        if self.last_point is None:
            self.last_point = p
            return
        step = float(np.linalg.norm(p - self.last_point))
        if step >= MIN_STEP:
            self.distance += step
            self.class_distance[cls] += step
            self.last_point = p
            if self.first_motion is None:
                self.first_motion = t

    @property
    def explored_volume(self) -> float:
        return len(self.voxels) * VOXEL**3

    def snapshot(self, now: float, stuck_events: int, collisions: int, **goals: int) -> SimMetrics:
        """``goals``: the navigation stack's counts (SimMetrics.goals, goals_behind)."""
        share = self.class_distance / self.distance if self.distance > 0 else self.class_distance
        coverage = 100.0 * self.explored_volume / self.explorable_volume if self.explorable_volume > 0 else 0.0
        return SimMetrics(
            header=Header(stamp=now),
            world=self.world,
            explored_volume=self.explored_volume,
            explorable_volume=self.explorable_volume,
            coverage=coverage,
            distance=self.distance,
            turning=self.turning,
            time=0.0 if self.first_motion is None else now - self.first_motion,
            stuck_events=stuck_events,
            collisions=collisions,
            **goals,
            class_share={CLASSES[i]: float(s) for i, s in enumerate(share) if s > 0},
        )

    def write(self, folder: Path, metrics: SimMetrics, extra: dict | None = None) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        summary = metrics.model_dump(mode="json") | (extra or {})
        (folder / "metrics.json").write_text(json.dumps(summary, indent=2))
        with open(folder / "trajectory.csv", "w", newline="") as f:
            writer = csv.writer(f)
            writer.writerow(TRAJECTORY_FIELDS)
            writer.writerows(self.trajectory)
        columns, counts = self.voxels.columns()
        with open(folder / EXPLORED_FILE, "wb") as f:  # the map of what the explored volume counts
            np.savez_compressed(f, columns=columns.astype(np.int32), counts=counts.astype(np.int32), voxel=VOXEL)


def reachable_cells(world: World, start_xyz, vehicle: VehicleSettings, step: float = 0.5) -> np.ndarray:
    """Ground points (M, 3) the vehicle can reach from ``start_xyz``: a flood fill in waves over an xy
    grid of ``step``, each move checked by the vehicle's own probe (steps, slopes, obstacles)."""
    lo, hi = _region(world)
    shape = np.maximum(np.ceil((hi - lo) / step).astype(int), 1)
    height = np.full(shape, np.nan)
    start_cell = np.clip(np.floor((np.asarray(start_xyz[:2]) - lo) / step).astype(int), 0, shape - 1)
    height[tuple(start_cell)] = start_xyz[2]
    frontier = start_cell[None, :]
    moves = np.array([(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)])
    while len(frontier):
        cand = (frontier[:, None, :] + moves[None]).reshape(-1, 2)
        parent = np.repeat(frontier, len(moves), axis=0)
        inside = np.all((cand >= 0) & (cand < shape), axis=1)
        cand, parent = cand[inside], parent[inside]
        new = np.isnan(height[cand[:, 0], cand[:, 1]])
        cand, parent = cand[new], parent[new]
        if not len(cand):
            break
        start = np.column_stack([lo + (parent + 0.5) * step, height[parent[:, 0], parent[:, 1]]])
        probe = probe_moves(world, start, lo + (cand + 0.5) * step, vehicle)
        cand, z = cand[probe.ok], probe.z[probe.ok]
        flat, first = np.unique(cand[:, 0] * shape[1] + cand[:, 1], return_index=True)
        frontier = cand[first]
        height[frontier[:, 0], frontier[:, 1]] = z[first]
    cells = np.argwhere(np.isfinite(height))
    return np.column_stack([lo + (cells + 0.5) * step, height[cells[:, 0], cells[:, 1]]])


def _region(world: World) -> tuple[np.ndarray, np.ndarray]:
    region = world.meta.get("region")
    if region is not None:
        return np.asarray(region[:2], float), np.asarray(region[2:], float)
    return world.bounds[0, :2].astype(float), world.bounds[1, :2].astype(float)


def spawn_point(world: World) -> np.ndarray:
    """The spawn's (x, y, ground z)."""
    x, y, _ = world.spawn
    return np.array([x, y, ground_at_spawn(world, x, y)])


def explorable_voxels(world: World, lidar: LidarSettings, vehicle: VehicleSettings, spacing: float = 0.5,
                      workers: int | None = None) -> int:
    places = reachable_cells(world, spawn_point(world), vehicle)
    k = max(1, int(round(spacing / 0.5)))
    lo, _ = _region(world)
    cells = np.floor((places[:, :2] - lo) / 0.5).astype(int)
    places = places[(cells[:, 0] % k == 0) & (cells[:, 1] % k == 0)]
    sensor = Lidar(lidar)
    voxels = VoxelSet(world.bounds)
    spread = 3 * lidar.noise_sigma

    def look(chunk: np.ndarray) -> None:  # Embree and the voxel marking release the GIL: threads share the cores
        for x, y, z in chunk:
            ranges, _, world_T_lidar, dirs = sensor.cast(world, base_matrix(x, y, z, 0.0))
            hit = np.isfinite(ranges) & (ranges >= lidar.min_range)
            d, r = dirs[hit].astype(np.float64), ranges[hit, None].astype(np.float64)
            # every voxel a noisy return could land in (±3 σ along the ray): floors and walls on voxel
            # boundaries fill two layers of voxels when measured, so they do here too
            voxels.add(world_T_lidar[:3, 3] + np.concatenate([d * (r - spread), d * r, d * (r + spread)]))

    workers = workers or os.cpu_count() or 1
    with ThreadPoolExecutor(workers) as pool:
        list(pool.map(look, np.array_split(places, 8 * workers)))
    log.info("%s: %d reachable places at %.1f m, %d voxels", world.name, len(places), spacing, len(voxels))
    return len(voxels)


def world_digest(world: World, lidar: LidarSettings, vehicle: VehicleSettings, spacing: float) -> str:
    h = hashlib.sha1()
    h.update(f"{world.name}|{world.seed}|{world.spawn}|{spacing}".encode())
    h.update(lidar.model_dump_json().encode() + vehicle.model_dump_json().encode())
    h.update(np.ascontiguousarray(world.mesh.vertices).tobytes() + np.ascontiguousarray(world.mesh.faces).tobytes())
    h.update(world.face_class.tobytes())
    return h.hexdigest()[:16]


def explorable_cache(world: World, lidar: LidarSettings, vehicle: VehicleSettings, cache_dir: str | Path,
                     spacing: float) -> Path:
    return Path(cache_dir) / f"explorable_{world.name}_{world.seed}_{world_digest(world, lidar, vehicle, spacing)}.json"


def explorable_volume(world: World, lidar: LidarSettings, vehicle: VehicleSettings, cache_dir: str | Path,
                      spacing: float = 0.5) -> float:
    """Ground-truth explorable volume (m³), cached on disk by world, seed, mesh and sensor/vehicle model."""
    path = explorable_cache(world, lidar, vehicle, cache_dir, spacing)
    if path.is_file():
        try:
            return float(json.loads(path.read_text())["explorable_volume"])
        except (ValueError, KeyError) as e:
            log.warning("ignoring unreadable cache %s: %s", path, e)
    log.info("%s seed %d: computing the explorable volume from every reachable place %.1f m apart (once for "
             "this world, seed and sensor: cached in %s)", world.name, world.seed, spacing, path.parent)
    count = explorable_voxels(world, lidar, vehicle, spacing)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"world": world.name, "seed": world.seed, "voxels": count,
                                "explorable_volume": count * VOXEL**3}))
    return count * VOXEL**3
