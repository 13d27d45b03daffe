"""The ground seen so far, a least-squares plane a cell, and how far a sweep's ground lies off it.

With the ground cut out of registration and the rest vertical (trunks, walls), little holds the
estimate's height, roll and pitch; the planes of the ground seen before do. A plane, not a cell's
lowest or first point: a ring's arc crosses a cell on a slope off its centre, the same way on every
slope, and that adds up."""

from __future__ import annotations

import numpy as np

MIN_CELL_POINTS = 12
MIN_SPREAD_M = 0.15  # a cell's points this far apart across their narrowest direction (one ring's arc: not)
MAX_RMS_M = 0.03  # a plane fitting its points worse than this is no ground (a wall's or a trunk's foot, a kerb)
MIN_MATCHES = 30  # sweep points over fitted cells needed for a height
TILT_LEVER_M = 0.5  # the slopes of a sweep's ground shrink by spread² / (spread² + this²) each way
SAME_SURFACE_M = 0.1  # further than this from the plane under it (past the sweep's median): another surface


class GroundPlanes:
    def __init__(self, cell_m: float):
        self.cell = cell_m
        self.index: dict[int, int] = {}
        self.sums = np.zeros((0, 10))  # n, x, y, z, xx, xy, yy, xz, yz, zz about each cell's centre

    def offset(self, points: np.ndarray, centre: np.ndarray) -> np.ndarray | None:
        """How far ``points`` (odometry frame) lie above the planes under them, as a plane about
        ``centre``: (height, slope along x, slope along y), fitted by least squares; None where too
        few lie over cells fitted well enough."""
        if not self.index:
            return None
        keys, local = self._cells(points)
        unique, which = np.unique(keys, return_inverse=True)
        rows = np.array([self.index.get(k, -1) for k in unique.tolist()])
        coef, good = self._planes(np.maximum(rows, 0))
        over = (good & (rows >= 0))[which]
        c, p = coef[which[over]], local[over]
        above = p[:, 2] - (c[:, 0] * p[:, 0] + c[:, 1] * p[:, 1] + c[:, 2])
        if len(above) < MIN_MATCHES:
            return None
        same = np.abs(above - np.median(above)) < SAME_SURFACE_M
        if same.sum() < MIN_MATCHES:
            return None
        d = points[over][same, :2] - centre[:2]
        design = np.column_stack([np.ones(len(d)), d])
        # the slopes shrunk where the points spread little that way (a corridor's width): no tilt from noise
        damping = np.diag([0.0, 1.0, 1.0]) * len(d) * TILT_LEVER_M**2
        return np.linalg.solve(design.T @ design + damping, design.T @ above[same])

    def add(self, points: np.ndarray) -> None:
        keys, local = self._cells(points)
        unique, which = np.unique(keys, return_inverse=True)
        rows = np.array([self.index.setdefault(k, len(self.index)) for k in unique.tolist()])
        if len(self.index) > len(self.sums):
            grown = np.zeros((max(len(self.index), 2 * len(self.sums)), 10))
            grown[: len(self.sums)] = self.sums
            self.sums = grown
        x, y, z = local.T
        for c, term in enumerate((np.ones_like(x), x, y, z, x * x, x * y, y * y, x * z, y * z, z * z)):
            self.sums[rows, c] += np.bincount(which, term, len(unique))

    def _cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ij = np.floor(points[:, :2] / self.cell).astype(np.int64)
        local = points.astype(np.float64)  # a copy
        local[:, :2] -= (ij + 0.5) * self.cell
        return ij[:, 0] * 4_294_967_296 + ij[:, 1], local

    def _planes(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Planes z = a x + b y + c of these cells, and which fit: enough points, spread, a small residual."""
        n, x, y, z, xx, xy, yy, xz, yz, zz = self.sums[rows].T
        a = np.stack([np.stack([xx, xy, x], -1), np.stack([xy, yy, y], -1), np.stack([x, y, n], -1)], 1)
        b = np.stack([xz, yz, z], -1)
        m = np.maximum(n, 1)
        vxx, vxy, vyy = xx / m - (x / m) ** 2, xy / m - x * y / m**2, yy / m - (y / m) ** 2
        narrowest = 0.5 * (vxx + vyy) - np.hypot(0.5 * (vxx - vyy), vxy)  # the smaller eigenvalue
        safe = (n >= MIN_CELL_POINTS) & (narrowest > MIN_SPREAD_M**2)
        coef = np.zeros((len(rows), 3))
        coef[safe] = np.linalg.solve(a[safe], b[safe][..., None])[..., 0]
        rms = np.sqrt(np.maximum(zz - np.einsum("ij,ij->i", coef, b), 0) / m)
        return coef, safe & (rms < MAX_RMS_M)
