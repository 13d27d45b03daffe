"""Voxel indices (as in ExploredUpdate) packed into one int64 key each, for O(1) set lookups.

21 bits per axis: indices in [-2^20, 2^20), +-1000 km at 1 m voxels. Sorted keys order voxels
like lexicographically sorted (x, y, z) rows.
"""

from __future__ import annotations

import numpy as np

BITS = 21
OFFSET = 1 << (BITS - 1)
MASK = (1 << BITS) - 1


def packable(voxels: np.ndarray) -> np.ndarray:
    return np.all((voxels >= -OFFSET) & (voxels < OFFSET), axis=1)


def pack(voxels: np.ndarray) -> np.ndarray:
    v = np.asarray(voxels, dtype=np.int64).reshape(-1, 3) + OFFSET
    return (v[:, 0] << (2 * BITS)) | (v[:, 1] << BITS) | v[:, 2]


def unpack(keys: np.ndarray) -> np.ndarray:
    k = np.asarray(keys, dtype=np.int64)
    return np.stack([(k >> (2 * BITS)) & MASK, (k >> BITS) & MASK, k & MASK], axis=1) - OFFSET
