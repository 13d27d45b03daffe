"""A 2-D costmap from registered LiDAR scans: unknown, free (ray traced to ground returns), occupied.

A cell is occupied when the returns in it (below ``max_obstacle_height`` above the ground under the
sensor) span more than ``obstacle_height`` in z, the same rule as the navigation stack's height grid:
a wall or a trunk is hit at several heights, flat ground or a gentle ramp is not. Mud is flat, so it
is free here, as it is to any geometric planner.
"""

from __future__ import annotations

import numpy as np

UNKNOWN, FREE, OCCUPIED = 0, 1, 2


def along_rays(origin: np.ndarray, ends: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step`` (or closer) from ``origin`` towards each of ``ends``, the end left out: the
    fractions of the way (k) and the points (n × k × dims)."""
    steps = int(np.ceil(np.max(np.linalg.norm(ends - origin, axis=1)) / step))
    t = np.linspace(0.0, 1.0, max(steps, 2), endpoint=False)
    return t, origin + t[None, :, None] * (ends - origin)[:, None, :]


class Costmap:
    def __init__(self, centre_xy: np.ndarray, extent: float, cell: float):
        self.cell = cell
        self.size = int(np.ceil(extent / cell))
        self.origin = np.asarray(centre_xy, dtype=np.float64) - extent / 2
        self.state = np.zeros((self.size, self.size), dtype=np.uint8)
        self.zmin = np.full((self.size, self.size), np.inf, dtype=np.float32)
        self.zmax = np.full((self.size, self.size), -np.inf, dtype=np.float32)

    def index(self, xy: np.ndarray) -> np.ndarray:
        return np.floor((np.asarray(xy)[..., :2] - self.origin) / self.cell).astype(np.int64)

    def centre(self, ij: np.ndarray) -> np.ndarray:
        return self.origin + (np.asarray(ij, dtype=np.float64) + 0.5) * self.cell

    def inside(self, ij: np.ndarray) -> np.ndarray:
        return np.all((ij >= 0) & (ij < self.size), axis=-1)

    def update(self, xyz: np.ndarray, sensor: np.ndarray, cfg) -> None:
        """Classify the cells the returns fall in, then ray-trace free space to the free ones."""
        rel = xyz - sensor
        dist = np.linalg.norm(rel[:, :2], axis=1)
        low = rel[:, 2] < cfg.max_obstacle_height - cfg.sensor_height
        keep = np.isfinite(dist) & (dist > 0.3) & (dist < cfg.max_range) & low
        xyz = xyz[keep]
        ij = self.index(xyz)
        inside = self.inside(ij)
        xyz, ij = xyz[inside], ij[inside]
        flat = ij[:, 0] * self.size + ij[:, 1]
        np.minimum.at(self.zmin.ravel(), flat, xyz[:, 2].astype(np.float32))
        np.maximum.at(self.zmax.ravel(), flat, xyz[:, 2].astype(np.float32))
        cells = np.unique(flat)
        spread = self.zmax.ravel()[cells] - self.zmin.ravel()[cells]
        self.state.ravel()[cells] = np.where(spread > cfg.obstacle_height, OCCUPIED, FREE)
        ends = xyz[self.state.ravel()[flat] == FREE][:: cfg.ray_stride]
        self._trace_free(sensor, ends)

    def _trace_free(self, sensor: np.ndarray, ends: np.ndarray) -> None:
        if len(ends) == 0:
            return
        _, pts = along_rays(sensor[:2], ends[:, :2], 0.5 * self.cell)
        ij = self.index(pts.reshape(-1, 2))
        ij = ij[self.inside(ij)]
        unknown = self.state[ij[:, 0], ij[:, 1]] == UNKNOWN
        self.state[ij[unknown, 0], ij[unknown, 1]] = FREE
