"""Local traversability: a height grid from registered LiDAR scans in a window that follows the robot.

Per cell the lowest and highest return. From those, derived layers (recomputed only after new scans):
- ground: the lowest height the cell can be reached at from its neighbourhood without exceeding the
  slope limit (a grey erosion with a cone), so a box top or a wall is high above its ground;
- obstacle: a cell with returns more than ``obstacle_height`` above that ground (plus the rise the
  slope limit allows across one cell, since where in a cell a return lies is unknown);
- steep: a ground cell whose central-difference slope in any of four directions exceeds the limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from services.validator.config import TraversabilitySettings

OK, UNOBSERVED, OBSTACLE, SLOPE, OFF_GROUND = "", "unobserved", "obstacle", "slope", "off_ground"


@dataclass(frozen=True)
class Layers:
    observed: np.ndarray
    zmin: np.ndarray
    obstacle: np.ndarray
    steep: np.ndarray


def disk_offsets(radius_cells: float) -> np.ndarray:
    r = int(np.ceil(radius_cells))
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    keep = np.hypot(dx, dy) <= radius_cells + 1e-9
    return np.stack([dx[keep], dy[keep]], axis=1)


class TraversabilityMap:
    """Cells are indexed [ix, iy] from ``origin`` (the integer world cell of the window's corner)."""

    def __init__(self, settings: TraversabilitySettings):
        self.s = settings
        self.n = max(3, int(round(settings.window_size / settings.cell_size)))
        self.origin: np.ndarray | None = None
        self.zmin = np.full((self.n, self.n), np.inf)
        self.zmax = np.full((self.n, self.n), -np.inf)
        self._layers: Layers | None = None
        self._tan = np.tan(np.radians(settings.max_slope_deg))
        radius_cells = settings.ground_radius / settings.cell_size
        r = int(np.ceil(radius_cells))
        dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
        dist = np.hypot(dx, dy) * settings.cell_size
        self._ground_footprint = dist <= settings.ground_radius + 1e-9
        self._ground_cone = -self._tan * dist  # erosion subtracts it: min(zmin_j + tan * d_ij)
        self._robot_offsets = disk_offsets(settings.robot_radius / settings.cell_size)

    def cells_of(self, xy: np.ndarray) -> np.ndarray:
        return np.floor(xy / self.s.cell_size).astype(np.int64) - self.origin

    def follow(self, position: np.ndarray) -> None:
        """Keep the window centred on the robot; cells that stay inside keep their heights."""
        wanted = np.floor(position[:2] / self.s.cell_size).astype(np.int64) - self.n // 2
        if self.origin is None:
            self.origin = wanted
            return
        shift = wanted - self.origin
        if np.all(shift == 0):
            return
        self.zmin = _shifted(self.zmin, shift, np.inf)
        self.zmax = _shifted(self.zmax, shift, -np.inf)
        self.origin = wanted
        self._layers = None

    def insert(self, points: np.ndarray, robot: np.ndarray) -> int:
        """Add a world-frame scan; returns how many points landed in the window."""
        self.follow(robot)
        pts = points[np.all(np.isfinite(points), axis=1)].astype(np.float64)
        horizontal = np.hypot(pts[:, 0] - robot[0], pts[:, 1] - robot[1])
        below_clearance = pts[:, 2] - robot[2] <= self.s.overhead_clearance + self.s.overhead_ratio * horizontal
        pts = pts[below_clearance]
        cells = self.cells_of(pts[:, :2])
        inside = np.all((cells >= 0) & (cells < self.n), axis=1)
        flat = cells[inside, 0] * self.n + cells[inside, 1]
        z = pts[inside, 2]
        np.minimum.at(self.zmin.reshape(-1), flat, z)
        np.maximum.at(self.zmax.reshape(-1), flat, z)
        self._layers = None
        return int(inside.sum())

    def layers(self) -> Layers:
        if self._layers is None:
            self._layers = self._derive()
        return self._layers

    def _derive(self) -> Layers:
        observed = np.isfinite(self.zmin)
        ground = ndimage.grey_erosion(
            self.zmin, footprint=self._ground_footprint, structure=self._ground_cone, mode="constant", cval=np.inf
        )
        slack = self._tan * self.s.cell_size * np.sqrt(2.0)
        with np.errstate(invalid="ignore"):
            obstacle = observed & (self.zmax - ground > self.s.obstacle_height + slack)
        ground_z = np.where(observed & ~obstacle, self.zmin, np.nan)
        return Layers(observed, self.zmin, obstacle, self._steep(ground_z))

    def _steep(self, ground_z: np.ndarray) -> np.ndarray:
        k = max(1, int(round(self.s.slope_baseline / self.s.cell_size)))
        padded = np.pad(ground_z, k, constant_values=np.nan)
        n = self.n
        steep = np.zeros((n, n), dtype=bool)
        for dx, dy in ((1, 0), (0, 1), (1, 1), (1, -1)):
            ahead = padded[k + k * dx : k + k * dx + n, k + k * dy : k + k * dy + n]
            behind = padded[k - k * dx : k - k * dx + n, k - k * dy : k - k * dy + n]
            run = 2 * k * self.s.cell_size * np.hypot(dx, dy)
            with np.errstate(invalid="ignore"):
                steep |= np.abs(ahead - behind) > self._tan * run
        return steep

    def classify(self, points: np.ndarray) -> np.ndarray:
        """Reason per candidate ("" when traversable); candidates outside the window are unobserved."""
        reasons = np.full(len(points), OK, dtype=object)
        if len(points) == 0:
            return reasons
        if self.origin is None:
            reasons[:] = UNOBSERVED if self.s.unobserved == "reject" else OK
            return reasons
        lay = self.layers()
        cells = self.cells_of(points[:, :2])
        inside = np.all((cells >= 0) & (cells < self.n), axis=1)
        cx, cy = np.clip(cells[:, 0], 0, self.n - 1), np.clip(cells[:, 1], 0, self.n - 1)
        own_observed = inside & lay.observed[cx, cy]
        foot = cells[:, None, :] + self._robot_offsets[None, :, :]
        foot_in = np.all((foot >= 0) & (foot < self.n), axis=2)
        fx, fy = np.clip(foot[..., 0], 0, self.n - 1), np.clip(foot[..., 1], 0, self.n - 1)
        near_obstacle = np.any(lay.obstacle[fx, fy] & foot_in, axis=1)
        near_steep = np.any(lay.steep[fx, fy] & foot_in, axis=1)
        off_ground = own_observed & (np.abs(points[:, 2] - lay.zmin[cx, cy]) > self.s.ground_tolerance)
        unobserved = ~own_observed & (self.s.unobserved == "reject")
        reasons[off_ground] = OFF_GROUND
        reasons[near_steep] = SLOPE
        reasons[near_obstacle] = OBSTACLE
        reasons[unobserved] = UNOBSERVED
        return reasons


def _shifted(grid: np.ndarray, shift: np.ndarray, fill: float) -> np.ndarray:
    """``out[i, j] = grid[i + sx, j + sy]`` where defined, ``fill`` elsewhere."""
    n = grid.shape[0]
    out = np.full_like(grid, fill)
    sx, sy = int(shift[0]), int(shift[1])
    if abs(sx) >= n or abs(sy) >= n:
        return out
    src_x, dst_x = slice(max(sx, 0), n + min(sx, 0)), slice(max(-sx, 0), n + min(-sx, 0))
    src_y, dst_y = slice(max(sy, 0), n + min(sy, 0)), slice(max(-sy, 0), n + min(-sy, 0))
    out[dst_x, dst_y] = grid[src_x, src_y]
    return out
