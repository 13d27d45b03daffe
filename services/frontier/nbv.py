"""Next-best-view exploration, in the family of NBVP and TARE's local planner.

Viewpoints are the reachable cells of a lattice ``viewpoint_spacing`` apart on the frontier costmap's
passable grid, at the sensor's height over their ground. A viewpoint's gain is the unseen volume its
LiDAR would see there (``voxels.VoxelMap.gain``); its score is NBVP's gain · exp(−λ · travel distance),
the distance along free cells from the robot. Views are scored best bound first (the unseen volume
within range, cheap), until no bound left can beat the best score.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from services.frontier.config import FrontierConfig
from services.frontier.core import inflation_cells, known_window, passable
from services.frontier.grid import Costmap
from services.frontier.voxels import VoxelMap

# 8-connected moves, each pair of neighbours once: (row step, column step, length in cells)
_MOVES = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, np.sqrt(2.0)), (1, -1, np.sqrt(2.0)))
_CHUNK = 256  # viewpoints scored at once


class Routes:
    """Shortest 8-connected routes over the ``ok`` cells of a grid from ``start``: their lengths (m, inf
    where unreachable) and, for a cell, the cell on its route no farther than a given length."""

    def __init__(self, ok: np.ndarray, start: np.ndarray, cell: float):
        self.cells = np.argwhere(ok)
        index = np.full(ok.shape, -1, np.int64)
        index[ok] = np.arange(len(self.cells))
        distance, self._previous = dijkstra(_graph(index, cell), directed=False, indices=int(index[tuple(start)]),
                                            return_predecessors=True)
        self.index = index
        self.distance = np.full(ok.shape, np.inf)
        self.distance[ok] = distance

    def towards(self, target: np.ndarray, reach: float) -> np.ndarray:
        """The cell on the route to ``target`` farthest along it within ``reach`` metres of travel."""
        node = int(self.index[tuple(target)])
        while self.distance[tuple(self.cells[node])] > reach and self._previous[node] >= 0:
            node = int(self._previous[node])
        return self.cells[node]


def _graph(index: np.ndarray, cell: float) -> csr_matrix:
    """The grid's 8-connected graph over the cells with an index (≥ 0), edges as long as the move."""
    rows, cols, lengths = [], [], []
    height, width = index.shape
    for di, dj, length in _MOVES:
        j0, j1 = max(0, -dj), width - max(0, dj)
        a, b = index[: height - di, j0:j1], index[di:, j0 + dj : j1 + dj]
        both = (a >= 0) & (b >= 0)
        rows.append(a[both])
        cols.append(b[both])
        lengths.append(np.full(int(both.sum()), length * cell))
    n = int(index.max()) + 1
    return csr_matrix((np.concatenate(lengths), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))


def next_best_view(costmap: Costmap, voxels: VoxelMap, start: np.ndarray, blacklist: list[np.ndarray],
                   cfg: FrontierConfig, taken: list[np.ndarray] = ()):
    """World xy of the best-scoring viewpoint whose gain is at least ``min_gain`` and of the point on its
    route ``max_goal_distance`` along (the viewpoint itself when nearer), or None when no view is worth it.
    Viewpoints within ``blacklist_radius`` of a failed goal, or ``viewpoint_spacing`` of a view already
    ``taken`` (a viewpoint reached: what it still sees unknown it did not map), are left out."""
    near = costmap.index(start)
    window = known_window(costmap, near)
    if window is None:
        return None
    lo, hi = window
    # Routes over every free cell (the navigation stack's finer grid finds its way through a doorway
    # that inflation would close here); viewpoints only where the robot stands clear of obstacles.
    free = passable(costmap.state, 0)[lo[0] : hi[0], lo[1] : hi[1]]
    free[tuple(near - lo)] = True
    routes = Routes(free, near - lo, costmap.cell)
    cells = _viewpoints(costmap, routes, lo, hi, blacklist, taken, cfg)
    sensors = view_sensors(costmap, cells + lo, start[2], cfg)
    unseen = voxels.unseen_near(sensors)
    discount = np.exp(-cfg.distance_weight * routes.distance[cells[:, 0], cells[:, 1]])
    bound = unseen * discount
    keep = np.flatnonzero(unseen >= cfg.min_gain)
    keep = keep[np.argsort(-bound[keep], kind="stable")]
    cells, sensors, discount, bound = cells[keep], sensors[keep], discount[keep], bound[keep]
    best, best_score = None, 0.0
    for first in range(0, len(cells), _CHUNK):
        if bound[first] <= best_score:
            break  # no viewpoint left can score more
        gain = voxels.gain(sensors[first : first + _CHUNK])
        score = np.where(gain >= cfg.min_gain, gain * discount[first : first + _CHUNK], 0.0)
        top = int(np.argmax(score))
        if score[top] > best_score:
            best, best_score = cells[first + top] + lo, float(score[top])
    if best is None:
        return None
    return costmap.centre(best), costmap.centre(routes.towards(best - lo, cfg.max_goal_distance) + lo)


def _viewpoints(costmap: Costmap, routes: Routes, lo: np.ndarray, hi: np.ndarray, blacklist, taken,
                cfg: FrontierConfig) -> np.ndarray:
    """Window cells of the lattice (fixed in the world) that are passable, reachable, not too close, and
    clear of failed goals and views taken."""
    spacing = max(1, round(cfg.viewpoint_spacing / costmap.cell))
    ok = passable(costmap.state, inflation_cells(cfg, costmap.cell))[lo[0] : hi[0], lo[1] : hi[1]]
    on_lattice = np.zeros_like(ok)
    on_lattice[(-lo[0]) % spacing :: spacing, (-lo[1]) % spacing :: spacing] = True
    cells = np.argwhere(ok & on_lattice & np.isfinite(routes.distance) & (routes.distance >= cfg.min_goal_distance))
    for centre, radius in [(c, cfg.blacklist_radius) for c in blacklist] + [(c, cfg.viewpoint_spacing) for c in taken]:
        cells = cells[np.max(np.abs(costmap.centre(cells + lo) - centre[:2]), axis=1) > radius]
    return cells


def view_sensors(costmap: Costmap, cells: np.ndarray, robot_z: float, cfg: FrontierConfig) -> np.ndarray:
    """Where the sensor would be at viewpoints (n × 3): over the lowest return in their cell, or the robot's ground."""
    ground = costmap.zmin[cells[:, 0], cells[:, 1]].astype(np.float64)
    height = np.where(np.isfinite(ground), ground, robot_z) + cfg.sensor_height
    return np.concatenate([costmap.centre(cells), height[:, None]], axis=1)
