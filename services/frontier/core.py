"""Nearest-frontier exploration: breadth-first search over free cells from the robot to a frontier.

A frontier cell is a free cell with an unknown 4-neighbour; frontiers smaller than
``min_frontier_cells`` are ignored and failed goals are blacklisted, as explore_lite does.
"""

from __future__ import annotations

import cv2
import numpy as np

from services.frontier.config import FrontierConfig
from services.frontier.grid import FREE, OCCUPIED, UNKNOWN, Costmap


def frontier_mask(state: np.ndarray) -> np.ndarray:
    unknown = (state == UNKNOWN).astype(np.uint8)
    near_unknown = cv2.dilate(unknown, np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)) > 0
    return (state == FREE) & near_unknown


def inflation_cells(cfg: FrontierConfig, cell: float) -> int:
    """Cells of inflation: those whose centres lie within ``robot_radius`` of an obstacle cell's centre."""
    return round(cfg.robot_radius / cell)


def passable(state: np.ndarray, inflate_cells: int) -> np.ndarray:
    occupied = (state == OCCUPIED).astype(np.uint8)
    if inflate_cells > 0:
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * inflate_cells + 1, 2 * inflate_cells + 1))
        occupied = cv2.dilate(occupied, kernel)
    return (state == FREE) & (occupied == 0)


def nearest_frontier(costmap: Costmap, start: np.ndarray, blacklist: list[np.ndarray], cfg: FrontierConfig):
    """World xy of the nearest reachable frontier cell, or None when none is left."""
    state = costmap.state
    frontiers = frontier_mask(state)
    count, labels, stats, _ = cv2.connectedComponentsWithStats(frontiers.astype(np.uint8), connectivity=8)
    big = np.zeros(count, bool)
    big[1:] = stats[1:, cv2.CC_STAT_AREA] >= cfg.min_frontier_cells
    frontiers &= big[labels]
    for centre in blacklist:
        lo = costmap.index(centre - cfg.blacklist_radius)
        hi = costmap.index(centre + cfg.blacklist_radius) + 1
        frontiers[max(lo[0], 0) : hi[0], max(lo[1], 0) : hi[1]] = False
    ok = passable(state, inflation_cells(cfg, costmap.cell))
    frontiers &= ok  # a goal the robot can stand on, clear of obstacles
    near = costmap.index(start)
    r = int(np.ceil(cfg.min_goal_distance / costmap.cell))
    frontiers[max(near[0] - r, 0) : near[0] + r + 1, max(near[1] - r, 0) : near[1] + r + 1] = False
    return _wavefront(costmap, ok | frontiers, frontiers, near)


def known_window(costmap: Costmap, start: np.ndarray):
    """Index bounds (lo, hi) of the known part of the grid and the start, with a margin; None when nothing is known."""
    known = np.argwhere(costmap.state != UNKNOWN)
    if len(known) == 0:
        return None
    lo = np.maximum(np.minimum(known.min(axis=0), start) - 2, 0)
    hi = np.minimum(np.maximum(known.max(axis=0), start) + 3, costmap.size)
    return lo, hi


def _wavefront(costmap: Costmap, ok: np.ndarray, frontiers: np.ndarray, start: np.ndarray):
    """Breadth-first search as repeated 4-connected dilation inside the known part of the grid."""
    window = known_window(costmap, start)
    if window is None:
        return None
    lo, hi = window
    ok = ok[lo[0] : hi[0], lo[1] : hi[1]].astype(np.uint8)
    targets = frontiers[lo[0] : hi[0], lo[1] : hi[1]]
    reached = np.zeros_like(ok)
    reached[tuple(start - lo)] = 1
    ok[tuple(start - lo)] = 1
    cross = np.array([[0, 1, 0], [1, 1, 1], [0, 1, 0]], np.uint8)
    while True:
        hit = np.argwhere(reached.astype(bool) & targets)
        if len(hit):
            return costmap.centre(hit[0] + lo)
        grown = cv2.dilate(reached, cross) & ok
        if np.array_equal(grown, reached):
            return None
        reached = grown
