"""The explored region: voxels that held registered-scan points within a radius of the robot."""

from __future__ import annotations

import numpy as np

from schemas import ExploredUpdate, Header


class ExploredRegion:
    def __init__(self, voxel_size: float, radius: float):
        self.voxel_size = voxel_size
        self.radius = radius
        self.voxels: set[tuple[int, int, int]] = set()

    def add_scan(self, points: np.ndarray, robot: np.ndarray) -> np.ndarray:
        """Mark the voxels of points near the robot; returns the newly explored ones (k x 3)."""
        pts = points[np.all(np.isfinite(points), axis=1)]
        near = pts[np.linalg.norm(pts - robot, axis=1) <= self.radius]
        if len(near) == 0:
            return np.zeros((0, 3), dtype=np.int32)
        candidates = np.unique(np.floor(near / self.voxel_size).astype(np.int32), axis=0)
        fresh = [v for v in map(tuple, candidates.tolist()) if v not in self.voxels]
        self.voxels.update(fresh)
        return np.array(fresh, dtype=np.int32).reshape(-1, 3)

    def update(self, voxels: np.ndarray, now: float, full: bool = False) -> ExploredUpdate:
        return ExploredUpdate(
            header=Header(stamp=now), voxel_size=self.voxel_size, voxels=voxels, full=full, total=len(self.voxels)
        )

    def full_update(self, now: float) -> ExploredUpdate:
        return self.update(self.array(), now, full=True)

    def array(self) -> np.ndarray:
        return np.array(sorted(self.voxels), dtype=np.int32).reshape(-1, 3)

    def to_state(self) -> dict:
        return {"voxel_size": self.voxel_size, "radius": self.radius, "voxels": self.array().tolist()}

    @classmethod
    def from_state(cls, state: dict) -> ExploredRegion:
        region = cls(state["voxel_size"], state["radius"])
        region.voxels = set(map(tuple, state["voxels"]))
        return region

    def __len__(self) -> int:
        return len(self.voxels)
