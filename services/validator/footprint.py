"""The traversability rules evaluated only around candidates, with the same arithmetic as the full grid.

A candidate's verdict needs the obstacle and steep layers on its robot-radius disc only. Steep on a
disc cell reads the ground ``k`` cells ahead and behind in four directions, and ground (obstacle) on
any cell reads ``zmin`` within ``ground_radius``. So per candidate: the cells whose obstacle flag is
needed, each a min over the ground disc, gathered from a padded copy of the grid. Each term and
comparison is the one ``ndimage.grey_erosion`` and the full-grid slope test compute, so the flags are
bit-for-bit those of the full classification.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SLOPE_DIRECTIONS = ((1, 0), (0, 1), (1, 1), (1, -1))


def slope_limits(k: int, cell_size: float, tan: float) -> list[tuple[int, int, float]]:
    """(dx, dy, largest |rise|) of each central difference; shared by the full and the lazy path."""
    return [(dx, dy, tan * (2 * k * cell_size * np.hypot(dx, dy))) for dx, dy in SLOPE_DIRECTIONS]


@dataclass(frozen=True)
class Stencil:
    foot: np.ndarray  # (F, 2) robot-disc offsets
    needed: np.ndarray  # (Q, 2) offsets whose obstacle flag some disc cell reads
    foot_at: np.ndarray  # (F,) index of each disc cell in ``needed``
    ahead: np.ndarray  # (F, 4) index in ``needed`` of the cell k ahead, per slope direction
    behind: np.ndarray  # (F, 4)
    ground: np.ndarray  # (G, 2) ground-disc offsets
    structure: np.ndarray  # (G,) what the erosion subtracts at each ground offset
    pad: int  # cells of padding that keep every gathered index inside the padded grid
    foot_reach: int  # largest |offset| of the disc: farther outside the window, no disc cell is inside

    @classmethod
    def build(cls, foot: np.ndarray, k: int, footprint: np.ndarray, structure: np.ndarray) -> Stencil:
        shifts = [np.zeros(2, dtype=np.int64)] + [s * k * np.array(d) for d in SLOPE_DIRECTIONS for s in (1, -1)]
        rows = np.vstack([foot + s for s in shifts])
        needed, inverse = np.unique(rows, axis=0, return_inverse=True)
        inverse = inverse.reshape(len(shifts), len(foot))
        r = footprint.shape[0] // 2
        foot_reach = int(np.abs(foot).max(initial=0))
        pad = foot_reach + int(np.abs(needed).max(initial=0)) + r
        ground = np.argwhere(footprint) - r
        return cls(foot, needed, inverse[0], inverse[1::2].T, inverse[2::2].T, ground, structure[footprint], pad, foot_reach)


class LazyFlags:
    """Obstacle / steep flags on each candidate's disc; ``obstacle_above`` and ``limits`` as in the grid."""

    def __init__(self, stencil: Stencil, obstacle_above: float, limits: list[tuple[int, int, float]]):
        self.st = stencil
        self.obstacle_above = obstacle_above
        self.limits = [limit for _, _, limit in limits]

    def near(self, cells: np.ndarray, zmin: np.ndarray, zmax: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
        """(any obstacle, any steep cell) within the disc of each candidate cell, inside the n x n window
        only; ``zmin`` / ``zmax`` are the window padded by ``pad`` unobserved cells (inf / -inf)."""
        st = self.st
        near_obstacle, near_steep = np.zeros(len(cells), dtype=bool), np.zeros(len(cells), dtype=bool)
        close = (cells >= -st.foot_reach) & (cells < n + st.foot_reach)
        sel = np.flatnonzero(close[:, 0] & close[:, 1])
        if len(sel) == 0:
            return near_obstacle, near_steep
        q = cells[sel, None, :] + st.needed[None, :, :] + st.pad
        obstacle, ground_z = self._obstacle(q[..., 0] * zmin.shape[1] + q[..., 1], zmin, zmax)
        foot = cells[sel, None, :] + st.foot[None, :, :]
        foot_in = np.all((foot >= 0) & (foot < n), axis=2)
        near_obstacle[sel] = np.any(obstacle[:, st.foot_at] & foot_in, axis=1)
        near_steep[sel] = np.any(self._steep(ground_z) & foot_in, axis=1)
        return near_obstacle, near_steep

    def _obstacle(self, flat: np.ndarray, zmin: np.ndarray, zmax: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Obstacle flag and ground height (NaN: unobserved or obstacle) of the cells at flat indices."""
        zp = zmin.reshape(-1)
        zq = zp[flat]
        observed = np.isfinite(zq)
        at = flat[observed]
        offsets = self.st.ground[:, 0] * zmin.shape[1] + self.st.ground[:, 1]
        ground = (zp[at[:, None] + offsets[None, :]] - self.st.structure[None, :]).min(axis=1)
        obstacle = np.zeros(observed.shape, dtype=bool)
        obstacle[observed] = zmax.reshape(-1)[at] - ground > self.obstacle_above
        return obstacle, np.where(observed & ~obstacle, zq, np.nan)

    def _steep(self, ground_z: np.ndarray) -> np.ndarray:
        steep = np.zeros((len(ground_z), len(self.st.foot)), dtype=bool)
        with np.errstate(invalid="ignore"):
            for j, limit in enumerate(self.limits):
                steep |= np.abs(ground_z[:, self.st.ahead[:, j]] - ground_z[:, self.st.behind[:, j]]) > limit
        return steep
