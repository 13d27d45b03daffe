"""Flat hazards in view (mud, water) as world points for the navigation stack's keep-out layer.

LiDAR sees mud as flat free ground, so a geometric navigation stack plans straight across it on its way
to any goal, including goals the sampler chose well away from it. The label image shows it: every
``stride``-th row and column of hazard pixels with valid depth is projected to the world, one point
kept per ``cell``-wide square, and the navigation stack treats those cells as obstacles (the role of
CMU's added obstacles or a Nav2 keep-out layer).
"""

from __future__ import annotations

import numpy as np


def hazard_pixels(labels: np.ndarray, depth: np.ndarray, hazard: np.ndarray, z_range: tuple[float, float],
                  stride: int) -> tuple[np.ndarray, np.ndarray]:
    """(N x 2 int32 (u, v), N depths) of the hazard pixels (``hazard[id]``) on a ``stride`` grid."""
    if not hazard.any():
        return np.zeros((0, 2), np.int32), np.zeros(0, np.float32)
    first = stride // 2
    ids, z = labels[first::stride, first::stride], depth[first::stride, first::stride]
    with np.errstate(invalid="ignore"):  # NaN depth is outside the range
        v, u = np.nonzero(hazard[ids] & (z >= z_range[0]) & (z <= z_range[1]))
    pixels = np.column_stack([u * stride + first, v * stride + first]).astype(np.int32)
    return pixels, z[v, u].astype(np.float32)


def one_per_cell(points: np.ndarray, cell: float) -> np.ndarray:
    """The first of the points in each ``cell``-wide square of the xy plane, in their order."""
    if len(points) == 0:
        return points.reshape(0, 3)
    _, first = np.unique(np.floor(points[:, :2] / cell).astype(np.int64), axis=0, return_index=True)
    return points[np.sort(first)]
