"""A 2-D costmap from registered LiDAR scans: unknown, free (ray traced to ground returns), occupied."""

from __future__ import annotations

import numpy as np

UNKNOWN, FREE, OCCUPIED = 0, 1, 2


class Costmap:
    def __init__(self, centre_xy: np.ndarray, extent: float, cell: float):
        self.cell = cell
        self.size = int(np.ceil(extent / cell))
        self.origin = np.asarray(centre_xy, dtype=np.float64) - extent / 2
        self.state = np.zeros((self.size, self.size), dtype=np.uint8)

    def index(self, xy: np.ndarray) -> np.ndarray:
        return np.floor((np.asarray(xy)[..., :2] - self.origin) / self.cell).astype(np.int64)

    def centre(self, ij: np.ndarray) -> np.ndarray:
        return self.origin + (np.asarray(ij, dtype=np.float64) + 0.5) * self.cell

    def inside(self, ij: np.ndarray) -> np.ndarray:
        return np.all((ij >= 0) & (ij < self.size), axis=-1)

    def update(self, xyz: np.ndarray, sensor: np.ndarray, cfg) -> None:
        """Mark obstacle returns occupied and ray-trace free space to ground returns."""
        rel = xyz - sensor
        dist = np.linalg.norm(rel[:, :2], axis=1)
        keep = np.isfinite(dist) & (dist > 0.3) & (dist < cfg.max_range)
        xyz, rel, dist = xyz[keep], rel[keep], dist[keep]
        ground_z = -cfg.sensor_height
        is_ground = np.abs(rel[:, 2] - ground_z) < cfg.obstacle_height + cfg.ground_slope * dist
        self._trace_free(sensor, xyz[is_ground][:: cfg.ray_stride])
        hits = self.index(xyz[is_ground])
        hits = hits[self.inside(hits)]
        free = self.state[hits[:, 0], hits[:, 1]] != OCCUPIED
        self.state[hits[free, 0], hits[free, 1]] = FREE
        obstacles = self.index(xyz[~is_ground & (rel[:, 2] < 1.5)])
        obstacles = obstacles[self.inside(obstacles)]
        self.state[obstacles[:, 0], obstacles[:, 1]] = OCCUPIED

    def _trace_free(self, sensor: np.ndarray, ends: np.ndarray) -> None:
        if len(ends) == 0:
            return
        steps = int(np.ceil(np.max(np.linalg.norm(ends[:, :2] - sensor[:2], axis=1)) / (0.5 * self.cell)))
        t = np.linspace(0.0, 1.0, max(steps, 2), endpoint=False)
        pts = sensor[None, None, :2] + t[None, :, None] * (ends[:, None, :2] - sensor[None, None, :2])
        ij = self.index(pts.reshape(-1, 2))
        ij = ij[self.inside(ij)]
        unknown = self.state[ij[:, 0], ij[:, 1]] == UNKNOWN
        self.state[ij[unknown, 0], ij[unknown, 1]] = FREE
