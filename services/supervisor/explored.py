"""The explored region: voxels that held registered-scan points within a radius of the robot, and
farther, up to an open-space radius, where a strip as wide as ``strip_width`` runs free of obstacles
from the robot to them (open ground is explored farther; a room seen through a doorway is not).

Voxels are kept as packed int64 keys (21 bits per axis, so indices in [-2^20, 2^20): +-1000 km at
1 m voxels); a voxel outside that range is skipped and counted. Sorted keys order voxels like
lexicographically sorted (x, y, z) rows, so updates list voxels in the order ``np.unique`` gives.
For the state file the voxels are also kept in the order they were explored, as ready JSON text:
a save appends nothing and re-encodes nothing.
"""

from __future__ import annotations

import json

import numpy as np

from schemas import ExploredUpdate, Header
from schemas.voxels import pack, packable
from schemas.voxels import unpack as _unpack
from services.supervisor import checks

OBSTACLE_BAND = (0.5, 2.0)  # m above the robot's position: returns that block a strip (not ground, not canopy)
DIRECTIONS = 72  # the reach is found along this many headings round the robot
REACH_CELL = 0.25  # m: obstacle returns are thinned to one a square this wide first
STRIP_WIDTH = 1.5  # m, the default (and what a state file written without one gets)


def unpack(keys: np.ndarray) -> np.ndarray:
    return _unpack(keys).astype(np.int32)


class ExploredRegion:
    def __init__(self, voxel_size: float, radius: float, open_radius: float | None = None,
                 strip_width: float = STRIP_WIDTH):
        self.voxel_size = voxel_size
        self.radius = radius
        self.open_radius = radius if open_radius is None else open_radius  # at most radius: off
        self.strip_width = strip_width
        self.keys: set[int] = set()
        self.skipped = 0  # voxels outside the packable range, ever
        self._rows_json: list[str] = []  # per batch of fresh voxels, its rows as JSON ("[1, 2, 3], [1, 2, 4]")
        self._rows: list[np.ndarray] = []  # the same batches, (k, 3) int32
        self._sorted: np.ndarray | None = None

    def add_scan(self, points: np.ndarray, robot: np.ndarray) -> np.ndarray:
        """Mark the voxels of points near the robot; returns the newly explored ones (k x 3)."""
        robot = np.asarray(robot, dtype=np.float64)
        near = self._near(points, robot, max(self.radius, self.open_radius))
        if self.open_radius > self.radius:
            near = near[self._in_reach(near, robot)]
        if len(near) == 0:
            return np.zeros((0, 3), dtype=np.int32)
        voxels = np.floor(near / self.voxel_size).astype(np.int32)
        ok = packable(voxels)
        self.skipped += int(len(ok) - ok.sum())
        keys = self.keys
        fresh = [k for k in np.unique(pack(voxels[ok])).tolist() if k not in keys]
        return self._add(fresh)

    def add_voxels(self, voxels: np.ndarray) -> np.ndarray:
        """Mark these voxels (k x 3, the journal's); returns the ones not marked before."""
        voxels = np.asarray(voxels, dtype=np.int32).reshape(-1, 3)
        keys = self.keys
        return self._add([k for k in dict.fromkeys(pack(voxels[packable(voxels)]).tolist()) if k not in keys])

    @staticmethod
    def _near(points: np.ndarray, robot: np.ndarray, radius: float) -> np.ndarray:
        """The points (float64) within ``radius``: a float32 squared-distance pass with a margin for its
        rounding, then the exact float64 test on the few that pass (non-finite points never pass)."""
        margin = 1e-3 * radius + 1e-5 * (float(np.abs(robot).max()) + radius)
        with np.errstate(invalid="ignore", over="ignore"):
            p32, r32 = np.asarray(points, dtype=np.float32), robot.astype(np.float32)
            dx, dy, dz = (p32[:, i] - r32[i] for i in range(3))
            maybe = dx * dx + dy * dy + dz * dz <= np.float32((radius + margin) ** 2)
        near = np.asarray(points[maybe], dtype=np.float64)
        return near[np.linalg.norm(near - robot, axis=1) <= radius]

    def _in_reach(self, near: np.ndarray, robot: np.ndarray) -> np.ndarray:
        """Within ``radius``, or within the free reach of the strip along the point's heading."""
        offset = near[:, :2] - robot[:2]
        height = near[:, 2] - robot[2]
        blocking = offset[(height > OBSTACLE_BAND[0]) & (height < OBSTACLE_BAND[1])]
        blocking = np.unique(np.floor(blocking / REACH_CELL), axis=0) * REACH_CELL + REACH_CELL / 2
        heading = np.arange(DIRECTIONS) * (2 * np.pi / DIRECTIONS)
        along = blocking @ np.stack([np.cos(heading), np.sin(heading)])  # (obstacles, headings)
        across = blocking @ np.stack([-np.sin(heading), np.cos(heading)])
        in_strip = (along > 0) & (np.abs(across) < self.strip_width / 2)
        reach = np.where(in_strip, along, np.inf).min(axis=0, initial=np.inf) + self.voxel_size  # the face too
        nearest = np.rint(np.arctan2(offset[:, 1], offset[:, 0]) / (2 * np.pi / DIRECTIONS)).astype(int) % DIRECTIONS
        distance = np.linalg.norm(near - robot, axis=1)
        return (distance <= self.radius) | (np.hypot(offset[:, 0], offset[:, 1]) <= reach[nearest])

    def _add(self, fresh: list[int]) -> np.ndarray:
        if not fresh:
            return np.zeros((0, 3), dtype=np.int32)
        self.keys.update(fresh)
        voxels = unpack(np.array(fresh, dtype=np.int64))
        self._rows.append(voxels)
        self._rows_json.append(json.dumps(voxels.tolist())[1:-1])
        self._sorted = None
        return voxels

    def update(self, voxels: np.ndarray, now: float, full: bool = False) -> ExploredUpdate:
        return ExploredUpdate(
            header=Header(stamp=now), voxel_size=self.voxel_size, voxels=voxels, full=full, total=len(self.keys)
        )

    def full_update(self, now: float) -> ExploredUpdate:
        return self.update(self.array(), now, full=True)

    def array(self) -> np.ndarray:
        """Every voxel, rows sorted lexicographically."""
        if self._sorted is None:
            self._sorted = unpack(np.sort(np.fromiter(self.keys, dtype=np.int64, count=len(self.keys)))).reshape(-1, 3)
            self._sorted.flags.writeable = False  # cached and handed out
        return self._sorted

    def to_state(self) -> dict:
        """Voxels in the order they were explored (the order the state file has them in)."""
        voxels = np.concatenate(self._rows) if self._rows else np.zeros((0, 3), dtype=np.int32)
        return {**self._settings(), "voxels": voxels.tolist()}

    def state_json(self) -> str:
        """``json.dumps(self.to_state())`` without re-encoding the voxels."""
        head = json.dumps(self._settings())[:-1]
        return head + ', "voxels": [' + ", ".join(self._rows_json) + "]}"

    @classmethod
    def from_state(cls, state: dict) -> ExploredRegion:
        radius = checks.positive(state["radius"])
        region = cls(checks.positive(state["voxel_size"]), radius, checks.positive(state.get("open_radius", radius)),
                     checks.positive(state.get("strip_width", STRIP_WIDTH)))
        voxels = checks.voxels(state["voxels"])
        ok = packable(voxels)
        region.skipped = int(len(ok) - ok.sum())
        keys = pack(voxels[ok]).tolist()
        _, first = np.unique(keys, return_index=True)  # a file listing a voxel twice still holds it once
        region._add([keys[i] for i in np.sort(first)])
        return region

    def _settings(self) -> dict:
        return {"voxel_size": self.voxel_size, "radius": self.radius, "open_radius": self.open_radius,
                "strip_width": self.strip_width}

    def __len__(self) -> int:
        return len(self.keys)
