"""The local navigation stack's map: a rolling height grid from LiDAR returns and shortest paths on it.

Like FALCO's terrain map it knows geometry: a cell is an obstacle when its highest return stands
more than ``obstacle_height`` above the local ground; mud is flat, so it is free; unknown is free.
Like CMU's added obstacles (or a Nav2 keep-out layer) it also takes cells marked from outside: the
hazard cells the sampler sees in the label image (mud, water) count as obstacles too.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.csgraph import dijkstra

from sim_bridge.config import NavSettings

LETHAL_COST = np.inf
NEAR_COST = 4.0  # extra cost per metre at the vehicle's radius, falling to 0 at the inflation distance
FREED_COST = 1 + 2 * NEAR_COST  # a lethal cell a robot inside it may drive out over
HAZARD_ESCAPE_M = 6.0  # a robot standing in a hazard may drive this far over hazard cells to leave it
ESCAPE_REACH_CELLS = 50  # fewer reachable cells than this (about 3 m²): the robot is boxed in
OFF_WINDOW_GAP_WEIGHT = 2.0  # towards a goal off the window: a metre nearer it is worth two of path


@dataclass
class GridPath:
    cells: np.ndarray  # (K, 2) window indices from start to target
    xy: np.ndarray  # (K, 2) world cell centres
    length: float  # m along the cells
    target_gap: float  # m from the last cell to the goal (when the goal is off the window)


def _neighbour_edges(n: int):
    """CSR structure of the 8-connected n × n grid and each edge's length in cells."""
    idx = np.arange(n * n).reshape(n, n)
    rows, cols, lengths = [], [], []
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == dj == 0:
                continue
            a = idx[max(0, -di) : n - max(0, di), max(0, -dj) : n - max(0, dj)]
            b = idx[max(0, di) : n + min(0, di) or None, max(0, dj) : n + min(0, dj) or None]
            rows.append(a.ravel())
            cols.append(b.ravel())
            lengths.append(np.full(a.size, np.hypot(di, dj)))
    r, c, w = np.concatenate(rows), np.concatenate(cols), np.concatenate(lengths)
    order = np.lexsort((c, r))
    r, c, w = r[order], c[order], w[order]
    return np.searchsorted(r, np.arange(n * n + 1)).astype(np.int32), c.astype(np.int32), r, w


def _shifted(a: np.ndarray, di: int, dj: int, fill) -> np.ndarray:
    """Window content after moving the origin by (di, dj) cells; new cells are ``fill``."""
    out = np.full_like(a, fill)
    n = a.shape[0]
    if abs(di) < n and abs(dj) < n:
        src = a[max(0, di) : n + min(0, di), max(0, dj) : n + min(0, dj)]
        out[max(0, -di) : n + min(0, -di), max(0, -dj) : n + min(0, -dj)] = src
    return out


@njit(cache=True, nogil=True)
def _insert(points, z_limit, origin, cell, zmin, zmax):
    """Lowest and highest z per cell of the returns at or below ``z_limit`` (one pass, no temporaries)."""
    n = zmin.shape[0]
    for p in range(points.shape[0]):
        z = points[p, 2]
        if z > z_limit:
            continue
        i = np.int64(np.floor(points[p, 0] / cell)) - origin[0]
        j = np.int64(np.floor(points[p, 1] / cell)) - origin[1]
        if 0 <= i < n and 0 <= j < n:
            zmin[i, j] = min(zmin[i, j], np.float32(z))
            zmax[i, j] = max(zmax[i, j], np.float32(z))


class HeightGrid:
    def __init__(self, settings: NavSettings, radius: float, centre_xy):
        self.settings = settings
        self.radius = radius
        self.cell = settings.cell_m
        self.n = int(round(settings.window_m / self.cell))
        self.zmin = np.full((self.n, self.n), np.inf, np.float32)
        self.zmax = np.full((self.n, self.n), -np.inf, np.float32)
        self.bumped = np.zeros((self.n, self.n), bool)
        self.hazard = np.zeros((self.n, self.n), bool)
        self.origin = self._cell_of(np.asarray(centre_xy, float)) - self.n // 2
        self._indptr, self._indices, self._rows, self._lengths = _neighbour_edges(self.n)
        self._costs: tuple[np.ndarray, np.ndarray] | None = None
        self.escapes = 0  # plans made over slope cells because the robot was boxed in

    def _cell_of(self, xy: np.ndarray) -> np.ndarray:
        return np.floor(np.asarray(xy, float) / self.cell).astype(np.int64)

    def to_index(self, xy) -> np.ndarray:
        return self._cell_of(xy) - self.origin

    def centres(self, cells: np.ndarray) -> np.ndarray:
        return (np.asarray(cells) + self.origin + 0.5) * self.cell

    def inside(self, cells: np.ndarray) -> np.ndarray:
        cells = np.asarray(cells)
        return np.all((cells >= 0) & (cells < self.n), axis=-1)

    def recentre(self, xy) -> None:
        """Keep the robot within an eighth of the window of its centre by shifting whole cells."""
        offset = self.to_index(xy) - self.n // 2
        if np.all(np.abs(offset) <= self.n // 8):
            return
        di, dj = int(offset[0]), int(offset[1])
        self.zmin = _shifted(self.zmin, di, dj, np.inf)
        self.zmax = _shifted(self.zmax, di, dj, -np.inf)
        self.bumped = _shifted(self.bumped, di, dj, False)
        self.hazard = _shifted(self.hazard, di, dj, False)
        self.origin = self.origin + offset
        self._costs = None

    def add(self, points_world: np.ndarray, base_z: float) -> None:
        """Insert returns below the overhang clearance (ceilings and canopies do not block a ground robot)."""
        p = np.ascontiguousarray(points_world, dtype=np.float64).reshape(-1, 3)
        _insert(p, base_z + self.settings.overhang_clearance, self.origin, self.cell, self.zmin, self.zmax)
        self._costs = None

    def bump(self, xy) -> None:
        """Something the LiDAR did not show stopped the vehicle here: remember it as an obstacle."""
        cell = self.to_index(xy)
        if self.inside(cell):
            self.bumped[cell[0], cell[1]] = True
            self._costs = None

    def mark_hazards(self, xy: np.ndarray, size: float = 0.0) -> bool:
        """Mark the cells under these world points, each the centre of a ``size`` square, as hazards;
        True when a cell was new."""
        xy = np.asarray(xy, float).reshape(-1, 2)
        xy = xy[np.isfinite(xy).all(axis=1)]
        k = max(1, int(np.ceil(size / self.cell - 1e-9)))
        if k > 1:  # a square wider than a cell covers k × k of them
            steps = (np.arange(k) - (k - 1) / 2) * (size / k)
            xy = (xy[:, None, :] + np.stack(np.meshgrid(steps, steps), axis=-1).reshape(1, -1, 2)).reshape(-1, 2)
        cells = self.to_index(xy)
        cells = cells[self.inside(cells)]
        if not len(cells) or self.hazard[cells[:, 0], cells[:, 1]].all():
            return False
        self.hazard[cells[:, 0], cells[:, 1]] = True
        self._costs = None
        return True

    def obstacles(self, escape: bool = False) -> np.ndarray:
        return self.geometric_obstacles(escape) | self.hazard

    def geometric_obstacles(self, escape: bool = False) -> np.ndarray:
        """Tall and bumped cells; with ``escape``, not the cells whose excess a drivable slope explains."""
        # the lowest return in the window around each cell (a grey erosion; beyond the edge counts as none)
        window = np.ones((self.settings.ground_window, self.settings.ground_window), np.uint8)
        ground = cv2.erode(self.zmin, window, borderType=cv2.BORDER_CONSTANT, borderValue=np.inf)
        limit = self.settings.obstacle_height + (self._slope_rise if escape else 0.0)
        with np.errstate(invalid="ignore"):
            tall = np.isfinite(self.zmax) & (self.zmax - ground > limit)
        return tall | self.bumped

    @property
    def _slope_rise(self) -> float:
        """What a drivable slope rises from a cell's far corner to its neighbourhood's lowest point."""
        span = self.cell * np.sqrt(2) * (self.settings.ground_window // 2 + 1)
        return float(np.tan(np.radians(self.settings.escape_slope_deg)) * span)

    def costs(self, escape: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(cost per cell, clearance in m): lethal within the vehicle radius, costly up to the inflation.
        The usual costs are cached until the map changes; the escape costs are rare and not kept."""
        if escape:
            return self._costs_around(self.obstacles(escape=True))
        if self._costs is None:
            self._costs = self._costs_around(self.obstacles())
        return self._costs

    def _costs_around(self, obstacles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        clearance = np.minimum(cv2.distanceTransform((~obstacles).astype(np.uint8), cv2.DIST_L2, 5), self.n) * self.cell
        lethal_r = self.radius + self.cell / 2
        span = max(self.settings.inflation_m - lethal_r, 1e-6)
        near = np.clip((self.settings.inflation_m - clearance) / span, 0, 1)
        cost = (1 + NEAR_COST * near**2).astype(np.float64)
        cost[clearance <= lethal_r] = LETHAL_COST
        return cost, clearance

    def plan(self, start_xy, goal_xy, tolerance: float) -> GridPath | None:
        """Cheapest path from the robot to the goal (or, off the window, towards it); None: no path.

        A robot boxed in (fewer than ``ESCAPE_REACH_CELLS`` reachable) by cells that are obstacles only
        because the ground there slopes (a hillside seen close up, denser returns) plans again with
        those cells free: the vehicle climbs what the height test calls an obstacle up to its slope limit."""
        start = self.to_index(start_xy)
        if not self.inside(start):
            return None
        path, reached = self._plan(self.costs(), start, start_xy, goal_xy, tolerance)
        if reached < ESCAPE_REACH_CELLS:
            self.escapes += 1
            path, _ = self._plan(self.costs(escape=True), start, start_xy, goal_xy, tolerance)
        return path

    def _plan(self, costs, start, start_xy, goal_xy, tolerance: float) -> tuple[GridPath | None, int]:
        """The path on these costs, and how many cells the last search reached."""
        cost, clearance = costs
        cost = self._free_start(cost, clearance, start)
        flat_cost = cost.reshape(-1)
        weights = self._lengths * (flat_cost[self._rows] + flat_cost[self._indices]) / 2
        graph = sp.csr_matrix((weights, self._indices, self._indptr), shape=(self.n**2, self.n**2))
        s_flat = int(start[0] * self.n + start[1])
        goal_xy = np.asarray(goal_xy, float)
        if not self.inside(self.to_index(goal_xy)):  # towards it: least path cost plus twice the rest straight
            # (counted once, the rest makes the start cell as good as any cell straight ahead: the robot stayed)
            pred, reachable, dist, gap = self._search(graph, s_flat, goal_xy, np.inf)
            k = int(np.argmin(dist * self.cell + OFF_WINDOW_GAP_WEIGHT * gap))
            return self._walk_back(pred, s_flat, int(reachable[k]), float(gap[k])), len(reachable)
        # a disc of 2.5 × the straight distance first (most goals), the whole window if that fails
        straight = np.linalg.norm(goal_xy - np.asarray(start_xy, float)) / self.cell
        for limit in (2.5 * straight + 20, np.inf):
            pred, reachable, dist, gap = self._search(graph, s_flat, goal_xy, limit)
            near = gap <= tolerance
            if near.any():  # the reachable cell nearest the goal, unless a much shorter path ends almost as close
                k = np.argmin(dist[near] * self.cell + 4 * gap[near])
                return self._walk_back(pred, s_flat, int(reachable[near][k]), 0.0), len(reachable)
        return None, len(reachable)

    def _search(self, graph, start: int, goal_xy: np.ndarray, limit: float):
        """Dijkstra from the start: predecessors, reachable cells, their path cost and distance to the goal."""
        dist, pred = dijkstra(graph, directed=True, indices=start, return_predecessors=True, limit=limit)
        reachable = np.nonzero(np.isfinite(dist))[0]
        centres = self.centres(np.column_stack([reachable // self.n, reachable % self.n]))
        return pred, reachable, dist[reachable], np.linalg.norm(centres - goal_xy, axis=1)

    def _free_start(self, cost: np.ndarray, clearance: np.ndarray, start: np.ndarray) -> np.ndarray:
        """A robot pushed into its own lethal zone may still drive out of it, but not through the obstacle
        cells themselves (a bumped door jamb included): only their inflation is freed near the start.
        A robot standing in a hazard (mud it did not see in time) may also drive out over hazard cells."""
        if np.isfinite(cost[start[0], start[1]]):
            return cost
        cost = cost.copy()
        in_hazard = self.hazard[start[0], start[1]]
        r = int(np.ceil((HAZARD_ESCAPE_M if in_hazard else 0.5) / self.cell))
        lo, hi = np.maximum(start - r, 0), np.minimum(start + r + 1, self.n)
        window = (slice(lo[0], hi[0]), slice(lo[1], hi[1]))
        drivable = clearance[window] > 0
        if in_hazard:  # a hazard cell that is also tall or bumped stays an obstacle
            drivable |= self.hazard[window] & ~self.geometric_obstacles()[window]
        block = cost[window]
        block[~np.isfinite(block) & drivable] = FREED_COST
        cost[start[0], start[1]] = FREED_COST
        return cost

    def _walk_back(self, pred: np.ndarray, start: int, target: int, target_gap: float) -> GridPath:
        chain = [target]
        while chain[-1] != start:
            chain.append(int(pred[chain[-1]]))
        flat = np.array(chain[::-1])
        cells = np.column_stack([flat // self.n, flat % self.n])
        xy = self.centres(cells)
        length = float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum())
        return GridPath(cells, xy, length, target_gap)
