"""The region checks: exploration boundary, taboo cubes, explored voxels."""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path

from schemas import ExploredUpdate, TabooList
from schemas.voxels import pack, packable
from services.validator.config import BoundarySettings


class Boundary:
    def __init__(self, settings: BoundarySettings):
        self.box = None if settings.box is None else np.asarray(settings.box, dtype=np.float64).reshape(2, 3)
        self.polygon = None if settings.polygon is None else Path(np.asarray(settings.polygon, dtype=np.float64))

    def inside(self, points: np.ndarray) -> np.ndarray:
        ok = np.ones(len(points), dtype=bool)
        if self.box is not None:
            ok &= np.all((points >= self.box[0]) & (points <= self.box[1]), axis=1)
        if self.polygon is not None and len(points):
            ok &= self.polygon.contains_points(points[:, :2])
        return ok


class TabooRegions:
    """The supervisor's latest taboo list; entries whose expiry has passed (message time) are ignored."""

    def __init__(self) -> None:
        self.centres = np.zeros((0, 3))
        self.half_sizes = np.zeros(0)
        self.expires = np.zeros(0)

    def replace(self, msg: TabooList) -> None:
        if not (len(msg.centres) == len(msg.half_sizes) == len(msg.expires)):
            raise ValueError(
                f"taboo list lengths differ: {len(msg.centres)} centres, {len(msg.half_sizes)} sizes, {len(msg.expires)} expiries"
            )
        self.centres, self.half_sizes, self.expires = msg.centres.copy(), msg.half_sizes.copy(), msg.expires.copy()

    def drop_expired(self, now: float) -> None:
        keep = self.expires > now
        self.centres, self.half_sizes, self.expires = self.centres[keep], self.half_sizes[keep], self.expires[keep]

    def hits(self, points: np.ndarray, radius: float, now: float) -> np.ndarray:
        """True where a sphere of ``radius`` around the point intersects an active cube."""
        self.drop_expired(now)
        if len(self.centres) == 0 or len(points) == 0:
            return np.zeros(len(points), dtype=bool)
        excess = np.abs(points[:, None, :] - self.centres[None, :, :]) - self.half_sizes[None, :, None]
        distance = np.linalg.norm(np.maximum(excess, 0.0), axis=2)
        return np.any(distance <= radius, axis=1)

    def __len__(self) -> int:
        return len(self.centres)


class ExploredVoxels:
    """The supervisor's explored set, mirrored from its updates as packed int64 keys (21 bits per axis,
    the supervisor's packing); a lookup is a set membership test. A voxel beyond +-2^20 is never held."""

    def __init__(self, z_tolerance: float):
        self.z_tolerance = z_tolerance
        self.voxel_size: float | None = None
        self.keys: set[int] = set()

    def apply(self, msg: ExploredUpdate) -> None:
        if msg.full or msg.voxel_size != self.voxel_size:
            self.keys = set()
        self.voxel_size = msg.voxel_size
        voxels = np.asarray(msg.voxels, dtype=np.int64).reshape(-1, 3)
        self.keys.update(pack(voxels[packable(voxels)]).tolist())

    def contains(self, points: np.ndarray) -> np.ndarray:
        if self.voxel_size is None or not self.keys or len(points) == 0:
            return np.zeros(len(points), dtype=bool)
        found = np.zeros(len(points), dtype=bool)
        for dz in (0.0, -self.z_tolerance, self.z_tolerance):
            voxels = np.floor((points + [0.0, 0.0, dz]) / self.voxel_size).astype(np.int64)
            ok = packable(voxels)
            keys = pack(np.where(ok[:, None], voxels, 0)).tolist()
            found |= ok & np.fromiter((k in self.keys for k in keys), dtype=bool, count=len(keys))
        return found

    def __len__(self) -> int:
        return len(self.keys)
