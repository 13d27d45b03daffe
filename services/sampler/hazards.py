"""Flat hazards in view (mud, water) as world points for the navigation stack's keep-out layer.

LiDAR sees mud as flat free ground, so a geometric navigation stack plans straight across it on its way
to any goal, including goals the sampler chose well away from it. The label image shows it: every
``stride``-th row and column of hazard pixels with valid depth is projected to the world, one point
kept per ``cell``-wide square, and the navigation stack treats those cells as obstacles (the role of
CMU's added obstacles or a Nav2 keep-out layer).
"""

from __future__ import annotations

import numpy as np
from numba import njit


def hazard_pixels(labels: np.ndarray, depth: np.ndarray, hazard: np.ndarray, z_range: tuple[float, float],
                  stride: int) -> tuple[np.ndarray, np.ndarray]:
    """(N x 2 int32 (u, v), N depths) of the hazard pixels (``hazard[id]``) on a ``stride`` grid."""
    if not hazard.any():
        return np.zeros((0, 2), np.int32), np.zeros(0, np.float32)
    return _on_grid(labels, depth, hazard, float(z_range[0]), float(z_range[1]), int(stride))


@njit(cache=True, nogil=True)
def _on_grid(labels, depth, hazard, z_min, z_max, stride):
    # one compiled pass: most frames show no hazard, and whole-image numpy masks cost more than the loop
    first = stride // 2
    rows, cols = (labels.shape[0] - first + stride - 1) // stride, (labels.shape[1] - first + stride - 1) // stride
    pixels = np.empty((rows * cols, 2), np.int32)
    z = np.empty(rows * cols, np.float32)
    n = 0
    for v in range(first, labels.shape[0], stride):
        for u in range(first, labels.shape[1], stride):
            d = depth[v, u]
            if hazard[labels[v, u]] and z_min <= d <= z_max:  # NaN fails both comparisons
                pixels[n, 0], pixels[n, 1], z[n] = u, v, d
                n += 1
    return pixels[:n].copy(), z[:n].copy()


def one_per_cell(points: np.ndarray, cell: float) -> np.ndarray:
    """The first of the points in each ``cell``-wide square of the xy plane, in their order."""
    if len(points) == 0:
        return points.reshape(0, 3)
    _, first = np.unique(np.floor(points[:, :2] / cell).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]
