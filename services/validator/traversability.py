"""Local traversability: a height grid from registered LiDAR scans in a window that follows the robot.

Per cell the lowest and highest return. From those, derived layers (recomputed only after new scans):
- ground: the lowest height the cell can be reached at from its neighbourhood without exceeding the
  slope limit (a grey erosion with a cone), so a box top or a wall is high above its ground;
- obstacle: a cell with returns more than ``obstacle_height`` above that ground (plus the rise the
  slope limit allows across one cell, since where in a cell a return lies is unknown);
- steep: a ground cell whose central-difference slope in any of four directions exceeds the limit.

A batch of candidates is classified lazily, on the cells around each candidate only (footprint.py);
``classify_full`` derives the layers on the whole window, the reference the lazy path must equal.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from services.validator.config import TraversabilitySettings
from services.validator.footprint import LazyFlags, Stencil, slope_limits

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
        self.settings = settings
        self.n = max(3, int(round(settings.window_size / settings.cell_size)))
        self.origin: np.ndarray | None = None
        self.robot: np.ndarray | None = None  # where the last scan was inserted from
        self._layers: Layers | None = None
        self._tan = np.tan(np.radians(settings.max_slope_deg))
        radius_cells = settings.ground_radius / settings.cell_size
        r = int(np.ceil(radius_cells))
        dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
        dist = np.hypot(dx, dy) * settings.cell_size
        self._ground_footprint = dist <= settings.ground_radius + 1e-9
        self._ground_cone = -self._tan * dist  # erosion subtracts it: min(zmin_j + tan * d_ij)
        self._robot_offsets = disk_offsets(settings.robot_radius / settings.cell_size)
        self._k = max(1, int(round(settings.slope_baseline / settings.cell_size)))
        self._limits = slope_limits(self._k, settings.cell_size, self._tan)
        self._obstacle_above = settings.obstacle_height + self._tan * settings.cell_size * np.sqrt(2.0)
        stencil = Stencil.build(self._robot_offsets, self._k, self._ground_footprint, self._ground_cone)
        self._lazy = LazyFlags(stencil, self._obstacle_above, self._limits)
        # The grids live inside unobserved padding, so the lazy path gathers around any candidate without
        # bounds checks; zmin and zmax are the window's views.
        size, inner = self.n + 2 * stencil.pad, slice(stencil.pad, stencil.pad + self.n)
        self._zmin_padded, self._zmax_padded = np.full((size, size), np.inf), np.full((size, size), -np.inf)
        self.zmin, self.zmax = self._zmin_padded[inner, inner], self._zmax_padded[inner, inner]

    def cells_of(self, xy: np.ndarray) -> np.ndarray:
        return np.floor(xy / self.settings.cell_size).astype(np.int64) - self.origin

    def follow(self, position: np.ndarray) -> None:
        """Keep the window centred on the robot; cells that stay inside keep their heights."""
        wanted = np.floor(position[:2] / self.settings.cell_size).astype(np.int64) - self.n // 2
        if self.origin is None:
            self.origin = wanted
            return
        shift = wanted - self.origin
        if np.all(shift == 0):
            return
        self.zmin[...] = _shifted(self.zmin, shift, np.inf)
        self.zmax[...] = _shifted(self.zmax, shift, -np.inf)
        self.origin = wanted
        self._layers = None

    def insert(self, points: np.ndarray, robot: np.ndarray) -> int:
        """Add a world-frame scan; returns how many points landed in the window."""
        self.follow(robot)
        x, y, z = (np.asarray(points[:, i], dtype=np.float64) for i in range(3))
        with np.errstate(invalid="ignore"):
            horizontal = np.hypot(x - robot[0], y - robot[1])
            keep = ~self._overhead(z - robot[2], horizontal)
        keep &= np.isfinite(x) & np.isfinite(y) & np.isfinite(z)
        self.robot = np.asarray(robot, dtype=np.float64)
        cx = np.floor(x[keep] / self.settings.cell_size).astype(np.int64) - self.origin[0]
        cy = np.floor(y[keep] / self.settings.cell_size).astype(np.int64) - self.origin[1]
        inside = (cx >= 0) & (cx < self.n) & (cy >= 0) & (cy < self.n)
        pad, size = self._lazy.st.pad, self._zmin_padded.shape[1]
        flat = (cx[inside] + pad) * size + (cy[inside] + pad)
        z = z[keep][inside]
        np.minimum.at(self._zmin_padded.reshape(-1), flat, z)
        np.maximum.at(self._zmax_padded.reshape(-1), flat, z)
        self._layers = None
        return len(flat)

    def _overhead(self, rise: np.ndarray, horizontal: np.ndarray) -> np.ndarray:
        """Higher above the robot than terrain ahead can rise: a canopy or a ceiling (NaN: False)."""
        with np.errstate(invalid="ignore"):
            return rise > self.settings.overhead_clearance + self.settings.overhead_ratio * horizontal

    def layers(self) -> Layers:
        if self._layers is None:
            self._layers = self._derive()
        return self._layers

    def _derive(self) -> Layers:
        observed = np.isfinite(self.zmin)
        ground = ndimage.grey_erosion(
            self.zmin, footprint=self._ground_footprint, structure=self._ground_cone, mode="constant", cval=np.inf
        )
        with np.errstate(invalid="ignore"):
            obstacle = observed & (self.zmax - ground > self._obstacle_above)
        ground_z = np.where(observed & ~obstacle, self.zmin, np.nan)
        return Layers(observed, self.zmin, obstacle, self._steep(ground_z))

    def _steep(self, ground_z: np.ndarray) -> np.ndarray:
        k, n = self._k, self.n
        padded = np.pad(ground_z, k, constant_values=np.nan)
        steep = np.zeros((n, n), dtype=bool)
        for dx, dy, limit in self._limits:
            ahead = padded[k + k * dx : k + k * dx + n, k + k * dy : k + k * dy + n]
            behind = padded[k - k * dx : k - k * dx + n, k - k * dy : k - k * dy + n]
            with np.errstate(invalid="ignore"):
                steep |= np.abs(ahead - behind) > limit
        return steep

    def classify(self, points: np.ndarray) -> np.ndarray:
        """Reason per candidate ("" when traversable); candidates outside the window are unobserved."""
        return self._reasons(points, self.near_lazy)

    def classify_full(self, points: np.ndarray) -> np.ndarray:
        """``classify`` from layers derived on the whole window: the reference the lazy path must equal."""
        return self._reasons(points, self.near_full)

    def near_lazy(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(an obstacle, a steep cell) within the robot disc of each cell, from the cells around it only."""
        return self._lazy.near(cells, self._zmin_padded, self._zmax_padded, self.n)

    def near_full(self, cells: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lay = self.layers()
        foot = cells[:, None, :] + self._robot_offsets[None, :, :]
        foot_in = np.all((foot >= 0) & (foot < self.n), axis=2)
        fx, fy = np.clip(foot[..., 0], 0, self.n - 1), np.clip(foot[..., 1], 0, self.n - 1)
        return np.any(lay.obstacle[fx, fy] & foot_in, axis=1), np.any(lay.steep[fx, fy] & foot_in, axis=1)

    def above_ground(self, points: np.ndarray, tolerance: float) -> np.ndarray:
        """Per point: more than ``tolerance`` above the lowest return the scans have there, or overhead (a
        tree's crown). One-sided: a return lies at or above the ground beneath it, so a point on the
        ground is never above it, even where only a crown over it was seen."""
        if len(points) == 0 or self.origin is None:
            return np.zeros(len(points), dtype=bool)
        _, inside, cx, cy, own_observed = self._cells(points)
        return self._off_ground(points, inside, cx, cy, own_observed, tolerance, above_only=True)

    def _cells(self, points: np.ndarray):
        """Each point's cell, whether it is in the window, its clipped index, whether it was observed."""
        cells = self.cells_of(points[:, :2])
        inside = np.all((cells >= 0) & (cells < self.n), axis=1)
        cx, cy = np.clip(cells[:, 0], 0, self.n - 1), np.clip(cells[:, 1], 0, self.n - 1)
        return cells, inside, cx, cy, inside & np.isfinite(self.zmin[cx, cy])

    def _lowest_near(self, cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
        """The lowest return within ``gap_ground_radius`` of each cell (NaN: none). LiDAR rings leave gaps
        of several metres at 10-15 m, where a camera still sees tree canopies."""
        r = int(np.ceil(self.settings.gap_ground_radius / self.settings.cell_size))
        lowest = np.array([self.zmin[max(x - r, 0) : x + r + 1, max(y - r, 0) : y + r + 1].min()
                           for x, y in zip(cx.tolist(), cy.tolist(), strict=True)], dtype=float).reshape(-1)
        return np.where(np.isfinite(lowest), lowest, np.nan)

    def _off_ground(self, points, inside, cx, cy, own_observed, tolerance: float, above_only: bool = False):
        """Further from the lowest return of the point's cell than ``tolerance``; over an unobserved cell,
        from the lowest within ``gap_ground_radius``, give or take the rise the slope limit allows there;
        or where the scans' overhead returns go."""
        ground, slack = np.full(len(points), np.nan), np.zeros(len(points))
        ground[own_observed] = self.zmin[cx[own_observed], cy[own_observed]]
        gap = np.flatnonzero(inside & ~own_observed)
        if len(gap):
            ground[gap] = self._lowest_near(cx[gap], cy[gap])
            slack[gap] = self.settings.gap_ground_radius * self._tan
        with np.errstate(invalid="ignore"):
            rise = points[:, 2] - ground
            off_ground = (rise if above_only else np.abs(rise)) > tolerance + slack  # NaN: False
        if self.robot is not None:  # where the scans' overhead returns go, a candidate cannot be ground
            rise, horizontal = points[:, 2] - self.robot[2], np.hypot(*(points[:, :2] - self.robot[:2]).T)
            off_ground |= self._overhead(rise, horizontal)
        return off_ground

    def _reasons(self, points: np.ndarray, near) -> np.ndarray:
        reasons = np.full(len(points), OK, dtype=object)
        if len(points) == 0:
            return reasons
        if self.origin is None:
            reasons[:] = UNOBSERVED if self.settings.unobserved == "reject" else OK
            return reasons
        cells, inside, cx, cy, own_observed = self._cells(points)
        near_obstacle, near_steep = near(cells)
        unobserved = ~own_observed & (self.settings.unobserved == "reject")
        reasons[self._off_ground(points, inside, cx, cy, own_observed, self.settings.ground_tolerance)] = OFF_GROUND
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
