"""A 3-D voxel map of what the LiDAR has seen, and the unseen volume a scan from a viewpoint would see.

Voxels are ``voxel_size`` cubes over the costmap's square, ``voxel_layers`` of them in z around the
first sensor height. A return occupies its voxel and frees those on its ray; the rest are unknown. A
view is cast as the LiDAR's fan (``view_rays`` azimuths × ``view_elevations`` over its vertical field
of view) out to ``max_range``: each ray stops at an occupied voxel and counts the unknown ones it passes
between the ground's voxel and ``view_height`` over the view's ground (what lies under the ground or in
the sky no scan maps), each with the volume its sample stands for. Unknown voxels a scan had in plain
sight within ``sure_range`` and left unknown (open sky, where no ray returns) are unseeable.
"""

from __future__ import annotations

import numpy as np

from services.frontier.config import FrontierConfig
from services.frontier.grid import FREE, OCCUPIED, UNKNOWN, along_rays

_CHUNK = 64  # viewpoints cast at once


class VoxelMap:
    def __init__(self, sensor: np.ndarray, cfg: FrontierConfig):
        self.cfg = cfg
        self.voxel = cfg.voxel_size
        side = int(np.ceil(cfg.extent / self.voxel))
        half = np.array([cfg.extent / 2, cfg.extent / 2, cfg.voxel_layers * self.voxel / 2])
        self.origin = np.asarray(sensor, dtype=np.float64) - half
        self.state = np.zeros((side, side, cfg.voxel_layers), dtype=np.uint8)
        self.unseeable = np.zeros(self.state.shape, dtype=bool)
        self._fan = _Fan(self.voxel, cfg)

    def index(self, xyz: np.ndarray) -> np.ndarray:
        return np.floor((np.asarray(xyz, dtype=np.float64) - self.origin) / self.voxel).astype(np.int64)

    def inside(self, ijk: np.ndarray) -> np.ndarray:
        return np.all((ijk >= 0) & (ijk < self.state.shape), axis=-1)

    def update(self, xyz: np.ndarray, sensor: np.ndarray) -> None:
        """Returns within ``max_range`` occupy their voxels; the voxels on the way to them are free."""
        rel = xyz - sensor
        dist = np.linalg.norm(rel, axis=1)
        keep = np.isfinite(dist) & (dist > 0.3) & (dist < self.cfg.max_range)
        xyz, dist = xyz[keep], dist[keep]
        ijk = self.index(xyz)
        hit = self.inside(ijk)
        self.state[tuple(ijk[hit].T)] = OCCUPIED
        ends, length = xyz[:: self.cfg.ray_stride], dist[:: self.cfg.ray_stride]
        if len(ends) == 0:
            return
        t, pts = along_rays(sensor, ends, 0.5 * self.voxel)
        short = (t[None, :] * length[:, None]) < length[:, None] - self.voxel  # stop a voxel short of the hit
        ijk = self.index(pts[short])
        ijk = ijk[self.inside(ijk)]
        unknown = self.state[tuple(ijk.T)] == UNKNOWN
        self.state[tuple(ijk[unknown].T)] = FREE

    def gain(self, sensors: np.ndarray) -> np.ndarray:
        """Unseen volume (m³) a scan from each sensor position (n × 3) would see."""
        gains = [np.zeros(0)]
        for lo in range(0, len(sensors), _CHUNK):
            ijk, unknown = self._cast(sensors[lo : lo + _CHUNK])
            unknown &= ~self.unseeable[tuple(np.moveaxis(ijk, -1, 0))]
            gains.append((unknown * self._fan.volume).sum(axis=(1, 2, 3)))
        return np.concatenate(gains)

    def mark_unseeable(self, sensor: np.ndarray) -> None:
        """After a scan: what it had in plain sight within ``sure_range`` and left unknown, no scan maps."""
        ijk, unknown = self._cast(np.asarray(sensor, dtype=np.float64)[None])
        unknown &= self._fan.radii <= self.cfg.sure_range
        self.unseeable[tuple(ijk[unknown].T)] = True

    def _cast(self, sensors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The fan's samples from each sensor position (n × azimuths × elevations × samples × 3 voxel
        indices, clipped to the map) and whether each is unknown and in sight (no occupied voxel before it)."""
        ijk = self.index(sensors[:, None, None, None, :] + self._fan.offsets[None])
        inside = self.inside(ijk)
        ijk = np.clip(ijk, 0, np.array(self.state.shape) - 1)
        state = np.where(inside, self.state[tuple(np.moveaxis(ijk, -1, 0))], OCCUPIED)  # the edge stops a ray
        in_sight = ~np.logical_or.accumulate(state == OCCUPIED, axis=-1)
        return ijk, (state == UNKNOWN) & in_sight

    def unseen_near(self, sensors: np.ndarray) -> np.ndarray:
        """Unknown, seeable volume (m³) in each view's band of heights within ``max_range`` in x and y:
        what bounds its gain (to the fan's sampling), cheap to compute."""
        unseen = (self.state == UNKNOWN) & ~self.unseeable
        ijk = self.index(sensors)
        reach = int(np.ceil(self.cfg.max_range / self.voxel))
        lo, hi = np.clip(ijk[:, :2] - reach, 0, unseen.shape[0]), np.clip(ijk[:, :2] + reach + 1, 0, unseen.shape[0])
        band = self._fan.band
        out = np.zeros(len(sensors))
        for k in np.unique(ijk[:, 2]):  # one integral image per sensor height
            column = unseen[:, :, max(k + band[0], 0) : max(k + band[1], 0)].sum(axis=2, dtype=np.int32)
            total = np.zeros((column.shape[0] + 1, column.shape[1] + 1), np.int64)
            total[1:, 1:] = column.cumsum(axis=0).cumsum(axis=1)
            at = ijk[:, 2] == k
            a, b = lo[at], hi[at]
            out[at] = total[b[:, 0], b[:, 1]] - total[a[:, 0], b[:, 1]] - total[b[:, 0], a[:, 1]] + total[a[:, 0], a[:, 1]]
        return np.minimum(out * self.voxel**3, self._fan.most)


class _Fan:
    """The LiDAR's rays as offsets from the sensor, and the volume (m³) each sample along a ray stands for."""

    def __init__(self, voxel: float, cfg: FrontierConfig):
        self.radii = np.arange(1, int(cfg.max_range / voxel) + 1) * voxel
        azimuth = np.linspace(0.0, 2 * np.pi, cfg.view_rays, endpoint=False)
        half = np.radians(cfg.lidar_fov_deg / 2)
        elevation = np.linspace(-half, half, cfg.view_elevations)
        unit = np.stack([np.cos(elevation)[None, :] * np.cos(azimuth)[:, None],
                         np.cos(elevation)[None, :] * np.sin(azimuth)[:, None],
                         np.broadcast_to(np.sin(elevation)[None, :], (cfg.view_rays, cfg.view_elevations))], axis=-1)
        self.offsets = unit[:, :, None, :] * self.radii[None, None, :, None]
        solid_angle = (2 * np.pi / cfg.view_rays) * (2 * half / max(cfg.view_elevations - 1, 1))
        # heights counted, from the sensor: the ground's voxel up to view_height over the ground
        low, high = -cfg.sensor_height - voxel, cfg.view_height - cfg.sensor_height
        counted = (self.offsets[..., 2] >= low) & (self.offsets[..., 2] < high)
        self.volume = np.where(counted, self.radii**2 * voxel * solid_angle, 0.0)  # r² dr dΩ, per sample
        self.band = (int(np.floor(low / voxel)), int(np.ceil(high / voxel)) + 1)  # in layers from the sensor's
        self.most = float(self.volume.sum())  # the gain of a view of unknown space only
