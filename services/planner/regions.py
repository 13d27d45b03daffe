"""Where waypoints may no longer be: the explored voxels and the taboo cubes (with expiry in message time)."""

from __future__ import annotations

import numpy as np

from schemas.voxels import OFFSET as _OFFSET
from schemas.voxels import pack


class ExploredRegion:
    """Set of explored voxel indices at ``voxel_size``; membership of a point is O(1)."""

    def __init__(self, voxel_size: float | None = None, keys=()):
        self.voxel_size = voxel_size
        self._keys: set[int] = set(np.asarray(keys, dtype=np.int64).tolist())

    def __len__(self) -> int:
        return len(self._keys)

    def update(self, voxel_size: float, voxels: np.ndarray, full: bool) -> None:
        """Merge (or, when ``full``, replace by) these voxels; a new voxel size starts the set afresh."""
        if full or (self.voxel_size is not None and voxel_size != self.voxel_size):
            self._keys.clear()
        self.voxel_size = voxel_size
        voxels = np.asarray(voxels, dtype=np.int64).reshape(-1, 3)
        in_range = np.all(np.abs(voxels) < _OFFSET, axis=1)
        self._keys.update(pack(voxels[in_range]).tolist())

    def contains(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        if self.voxel_size is None or not self._keys or len(points) == 0:
            return np.zeros(len(points), dtype=bool)
        voxels = np.floor(points / self.voxel_size).astype(np.int64)
        keys = pack(np.clip(voxels, -_OFFSET, _OFFSET - 1))
        return np.fromiter((k in self._keys for k in keys.tolist()), dtype=bool, count=len(keys))

    def keys(self) -> np.ndarray:
        return np.array(sorted(self._keys), dtype=np.int64)


class TabooRegions:
    """Axis-aligned cubes (centre, half size) that forbid waypoints until their expiry time."""

    def __init__(self, centres=(), half_sizes=(), expires=()):
        self.replace(centres, half_sizes, expires)

    def __len__(self) -> int:
        return len(self.centres)

    def replace(self, centres, half_sizes, expires) -> None:
        """The supervisor sends the whole list each time: it replaces ours."""
        self.centres = np.array(centres, dtype=float).reshape(-1, 3)
        self.half_sizes = np.array(half_sizes, dtype=float).ravel()
        self.expires = np.array(expires, dtype=float).ravel()

    def contains(self, points: np.ndarray, now: float) -> np.ndarray:
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        active = self.expires > now
        if not active.any() or len(points) == 0:
            return np.zeros(len(points), dtype=bool)
        offset = np.abs(points[:, None, :] - self.centres[active][None, :, :]).max(axis=2)
        return (offset <= self.half_sizes[active][None, :]).any(axis=1)
