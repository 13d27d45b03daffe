"""Mirrors of the supervisor's explored voxels and taboo cubes, for the services that check points against them.

At the edges: a voxel index that cannot be packed (voxels.py) is never held, and a point whose voxel
cannot be packed is never inside; a taboo list whose lengths differ is refused whole (ValueError)
and the previous one stays. Taboo entries past their expiry are kept (the supervisor's next list
replaces them) but ignored, so a lookup changes nothing.
"""

from __future__ import annotations

import numpy as np

from schemas.voxels import OFFSET, pack, packable


class ExploredVoxels:
    """The explored set at ``voxel_size`` as packed int64 keys; a point lookup is a set membership test."""

    def __init__(self, voxel_size: float | None = None, keys=()):
        self.voxel_size = voxel_size
        self._keys: set[int] = set(np.asarray(keys, dtype=np.int64).tolist())

    def __len__(self) -> int:
        return len(self._keys)

    def update(self, voxel_size: float, voxels: np.ndarray, full: bool) -> None:
        """Merge these voxel indices (replace the set by them when ``full``); a new voxel size starts afresh."""
        if full or voxel_size != self.voxel_size:
            self._keys.clear()
        self.voxel_size = voxel_size
        voxels = np.asarray(voxels, dtype=np.int64).reshape(-1, 3)
        self._keys.update(pack(voxels[packable(voxels)]).tolist())

    def contains(self, points: np.ndarray, z_tolerance: float = 0.0) -> np.ndarray:
        """True where a point's voxel is explored or, with ``z_tolerance``, the voxel that far above or
        below it is (ground points straddle voxel layers)."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        found = np.zeros(len(points), dtype=bool)
        if self.voxel_size is None or not self._keys or len(points) == 0:
            return found
        found |= self._holds(points)
        if z_tolerance:
            for dz in (-z_tolerance, z_tolerance):
                found |= self._holds(points + [0.0, 0.0, dz])
        return found

    def _holds(self, points: np.ndarray) -> np.ndarray:
        cells = np.floor(points / self.voxel_size)
        packed = np.all((cells >= -OFFSET) & (cells < OFFSET), axis=1)  # NaN compares False: never inside
        keys = pack(cells[packed].astype(np.int64)).tolist()
        held = np.zeros(len(points), dtype=bool)
        held[packed] = np.fromiter((k in self._keys for k in keys), dtype=bool, count=len(keys))
        return held

    def keys(self) -> np.ndarray:
        """The packed keys, sorted (the order of sorted voxel indices)."""
        return np.array(sorted(self._keys), dtype=np.int64)


class TabooRegions:
    """Axis-aligned cubes (centre, half size) that forbid points until their expiry (message time)."""

    def __init__(self, centres=(), half_sizes=(), expires=()):
        self.replace(centres, half_sizes, expires)

    def __len__(self) -> int:
        return len(self.centres)

    def replace(self, centres, half_sizes, expires) -> None:
        """The supervisor sends the whole list each time: it replaces ours. Raises ValueError, keeping
        ours, when the three lengths differ."""
        centres = np.array(centres, dtype=float).reshape(-1, 3)
        half_sizes = np.array(half_sizes, dtype=float).ravel()
        expires = np.array(expires, dtype=float).ravel()
        if not len(centres) == len(half_sizes) == len(expires):
            raise ValueError(
                f"taboo list lengths differ: {len(centres)} centres, {len(half_sizes)} half sizes, {len(expires)} expiries"
            )
        self.centres, self.half_sizes, self.expires = centres, half_sizes, expires

    def contains(self, points: np.ndarray, now: float, radius: float = 0.0) -> np.ndarray:
        """True where a point is in a cube still active at ``now`` or, with ``radius`` > 0, where the
        sphere of that radius around it meets one."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        active = self.expires > now
        if not active.any() or len(points) == 0:
            return np.zeros(len(points), dtype=bool)
        offset = np.abs(points[:, None, :] - self.centres[active][None, :, :])
        half = self.half_sizes[active]
        if radius == 0:
            return (offset.max(axis=2) <= half[None, :]).any(axis=1)
        distance = np.linalg.norm(np.maximum(offset - half[None, :, None], 0.0), axis=2)
        return (distance <= radius).any(axis=1)
