"""Ray-cast sensors: a VLP-16-like spinning LiDAR and a forward RGB-D camera with ground-truth labels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from schemas.geometry import Pose
from sim_bridge import kernels
from sim_bridge.config import CameraSettings, LidarSettings
from sim_bridge.render import DEFAULT_LOOK, Look, SparsePattern, shade, trace
from sim_bridge.world import World


def base_matrix(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """world -> base_link of the level vehicle."""
    t = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    t[:2, :2] = [[c, -s], [s, c]]
    t[:3, 3] = (x, y, z)
    return t


def rotate(v: np.ndarray, r: np.ndarray) -> np.ndarray:
    """v @ r.T for (N, 3) float32 rows (a BLAS 3 × 3 product is slow when OpenBLAS threads share cores)."""
    return kernels.rotate(np.ascontiguousarray(v, dtype=np.float32), np.ascontiguousarray(r, dtype=np.float32))


@dataclass
class LidarScan:
    points: np.ndarray  # (N, 3) float32 in the lidar frame
    time: np.ndarray  # (N,) float32, s after the sweep's stamp
    world: np.ndarray  # (N, 3) float64 returns in the world frame (noisy, as measured)
    classes: np.ndarray  # (N,) uint8 class of the surface hit
    ray: np.ndarray  # (N,) index of each point's ray in the beam pattern


class Lidar:
    """Beams × columns rays; columns sweep counter-clockwise from +x over one period.

    ``sweep`` casts each column from the vehicle's pose at its firing time (motion distortion, as a
    spinning LiDAR on a moving base measures); every point keeps its time after the sweep's start."""

    def __init__(self, settings: LidarSettings):
        self.settings = s = settings
        elevation = np.deg2rad(np.linspace(-s.fov_deg / 2, s.fov_deg / 2, s.beams) if s.beams > 1 else [0.0])
        azimuth = 2 * np.pi * np.arange(s.columns) / s.columns
        az, el = np.meshgrid(azimuth, elevation, indexing="ij")  # column-major: one column's beams together
        dirs = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1).reshape(-1, 3)
        self.dirs = dirs.astype(np.float32)
        self.beams = len(elevation)
        self.column_time = (np.arange(s.columns) / s.columns / s.rate_hz).astype(np.float32)
        self.ray_time = np.repeat(self.column_time, self.beams)
        self.mount = Pose.planar(0.0, 0.0, s.height)  # base_link -> lidar
        self._base_T_lidar = self.mount.matrix()
        self._zeros = np.zeros(len(self.dirs), np.float32)

    @property
    def rays(self) -> int:
        return len(self.dirs)

    @property
    def period(self) -> float:
        return 1.0 / self.settings.rate_hz

    def cast(self, world: World, world_T_base: np.ndarray):
        """Noise-free ranges and faces of every ray, with the lidar's world pose."""
        world_T_lidar = world_T_base @ self._base_T_lidar
        dirs_world = rotate(self.dirs, world_T_lidar[:3, :3])
        ranges, faces = world.cast(world_T_lidar[:3, 3], dirs_world, self.settings.max_range)
        return ranges, faces, world_T_lidar, dirs_world

    def scan(self, world: World, world_T_base: np.ndarray, rng: np.random.Generator | None) -> LidarScan:
        """The whole sweep from one pose."""
        world_T_lidar = world_T_base @ self._base_T_lidar
        return self._returns(world, world_T_lidar[:3, 3].reshape(1, 3), rotate(self.dirs, world_T_lidar[:3, :3]), rng)

    def sweep(self, world: World, track: np.ndarray, rng: np.random.Generator | None) -> LidarScan:
        """Each column from its own pose: ``track`` (columns, 4) is x, y, z, yaw of the level base."""
        yaw = np.repeat(track[:, 3], self.beams)
        c, s = np.cos(yaw).astype(np.float32), np.sin(yaw).astype(np.float32)
        d = self.dirs
        dirs_world = np.column_stack([c * d[:, 0] - s * d[:, 1], s * d[:, 0] + c * d[:, 1], d[:, 2]])
        origins = np.repeat(track[:, :3] + self._base_T_lidar[:3, 3], self.beams, axis=0)
        return self._returns(world, origins, dirs_world, rng)

    def _returns(self, world: World, origins: np.ndarray, dirs_world: np.ndarray,
                 rng: np.random.Generator | None) -> LidarScan:
        s = self.settings
        ranges, faces = world.cast(origins, dirs_world, s.max_range)
        noise = self._zeros if rng is None else rng.standard_normal(len(ranges), dtype=np.float32)
        return LidarScan(*kernels.lidar_returns(ranges, faces, self.dirs, dirs_world, np.ascontiguousarray(origins),
                                                noise, np.float32(s.noise_sigma), np.float32(s.min_range),
                                                np.float32(s.max_range), world.face_class, self.ray_time))


@dataclass
class CameraFrame:
    rgb: np.ndarray  # (H, W, 3) uint8
    depth: np.ndarray  # (H, W) float32, m along the optical axis, 0 = no return
    labels: np.ndarray  # (H, W) uint8 class ids


class Camera:
    """Pinhole camera; pixel (u, v) centres at integer coordinates, principal point at the image centre."""

    def __init__(self, settings: CameraSettings):
        self.settings = s = settings
        self.fx = self.fy = (s.width / 2) / np.tan(np.deg2rad(s.hfov_deg) / 2)
        self.cx, self.cy = (s.width - 1) / 2, (s.height - 1) / 2
        u, v = np.meshgrid(np.arange(s.width), np.arange(s.height))
        rays = np.stack([(u - self.cx) / self.fx, (v - self.cy) / self.fy, np.ones(u.shape)], axis=-1).reshape(-1, 3)
        self.dirs = (rays / np.linalg.norm(rays, axis=1, keepdims=True)).astype(np.float32)
        self.dirs_z = np.ascontiguousarray(self.dirs[:, 2])  # depth = range × this
        # optical axes in base_link: x right = -y, y down = -z, z forward = +x; then pitched down.
        optical = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
        base_T_optical = np.eye(4)
        base_T_optical[:3, :3] = Rotation.from_euler("y", s.pitch_deg, degrees=True).as_matrix() @ optical
        base_T_optical[:3, 3] = s.mount_xyz
        self.base_T_optical = base_T_optical
        self.mount = Pose.from_matrix(base_T_optical)
        self._noise: _NoiseBank | None = None
        self.pattern = SparsePattern.for_image(s.width, s.height) if s.sparse else None
        self._zeros = np.zeros(3 * len(self.dirs), np.float32)  # noise-free renders
        self._ones = np.ones(len(self.dirs), np.float32)

    def world_T_optical(self, world_T_base: np.ndarray) -> np.ndarray:
        return world_T_base @ self.base_T_optical

    def project(self, points_world: np.ndarray, world_T_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates (N, 2) and depth (N,) of world points."""
        optical_T_world = np.linalg.inv(self.world_T_optical(world_T_base))
        p = np.asarray(points_world, float).reshape(-1, 3) @ optical_T_world[:3, :3].T + optical_T_world[:3, 3]
        uv = np.column_stack([self.fx * p[:, 0] / p[:, 2] + self.cx, self.fy * p[:, 1] / p[:, 2] + self.cy])
        return uv, p[:, 2]

    def pixel_ray(self, uv: np.ndarray, world_T_base: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World origin and unit directions of the rays through (possibly fractional) pixels."""
        uv = np.asarray(uv, float).reshape(-1, 2)
        rays = np.column_stack([(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy, np.ones(len(uv))])
        t = self.world_T_optical(world_T_base)
        dirs = rays @ t[:3, :3].T
        return t[:3, 3], dirs / np.linalg.norm(dirs, axis=1, keepdims=True)

    def render(self, world: World, world_T_base: np.ndarray, rng: np.random.Generator | None,
               look: Look = DEFAULT_LOOK) -> CameraFrame:
        s = self.settings
        t = self.world_T_optical(world_T_base)
        dirs = rotate(self.dirs, t[:3, :3])
        ranges, group = trace(world, t[:3, 3], dirs, s.render_range, self.pattern)
        n = len(ranges)
        noise = self._noise_bank(rng)
        if noise is None:
            pixel_noise, depth_noise, draw = self._zeros[: 3 * n], self._zeros[:n], self._ones[:n]
        else:
            pixel_noise, depth_noise, draw = noise.normal(3 * n), noise.normal(n), noise.uniform(n)
        rgb, labels = shade(world, t[:3, 3], dirs, ranges, group, pixel_noise, s.rgb_noise, look)
        depth = np.empty(n, np.float32)
        kernels.depth(ranges, group, self.dirs_z, depth_noise, draw, np.float32(s.depth_noise_rel),
                      np.float32(s.dropout), np.float32(s.depth_min), np.float32(s.depth_max), depth)
        shape = (s.height, s.width)
        return CameraFrame(rgb.reshape(*shape, 3), depth.reshape(shape), labels.reshape(shape))

    def noise_drawn_from(self) -> dict | None:
        """The state its generator had when the noise was drawn (None: not drawn yet)."""
        return None if self._noise is None else self._noise.drawn_from

    def restore_noise(self, rng: np.random.Generator, drawn_from: dict | None) -> None:
        """Draw the noise again as it was drawn from ``drawn_from``, leaving ``rng`` where it is."""
        if drawn_from is None:
            return
        now = rng.bit_generator.state
        rng.bit_generator.state = drawn_from
        self._noise = _NoiseBank(3 * len(self.dirs), rng)
        rng.bit_generator.state = now

    def _noise_bank(self, rng: np.random.Generator | None) -> _NoiseBank | None:
        if rng is None:
            return None
        if self._noise is None or self._noise.rng is not rng:
            self._noise = _NoiseBank(3 * len(self.dirs), rng)
        return self._noise


class _NoiseBank:
    """Pre-drawn noise read at a random offset per frame: per-pixel noise at the cost of one slice.
    Drawn from (and advancing) the sensor's own Generator, so a seed still fixes every frame."""

    def __init__(self, size: int, rng: np.random.Generator):
        self.rng, self.drawn_from = rng, rng.bit_generator.state
        self._normal = rng.standard_normal(4 * size, dtype=np.float32)
        self._uniform = rng.random(2 * size, dtype=np.float32)

    def normal(self, n: int) -> np.ndarray:
        start = int(self.rng.integers(0, len(self._normal) - n + 1))
        return self._normal[start : start + n]

    def uniform(self, n: int) -> np.ndarray:
        start = int(self.rng.integers(0, len(self._uniform) - n + 1))
        return self._uniform[start : start + n]
