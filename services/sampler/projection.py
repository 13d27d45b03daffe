"""Sampled pixels to world points with the aligned depth, the intrinsics and the camera's pose.

Pixel (u, v) is the centre of column u, row v (OpenCV's convention, the one c_x, c_y are given in).
"""

from __future__ import annotations

import numpy as np

from schemas import CameraInfo, Pose


def pixels_to_optical(pixels: np.ndarray, z: np.ndarray, camera: CameraInfo) -> np.ndarray:
    """x = (u - c_x) z / f_x, y = (v - c_y) z / f_y, z: points in the optical frame (N x 3)."""
    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    z = np.asarray(z, dtype=np.float64).reshape(-1)
    x = (pixels[:, 0] - camera.cx) * z / camera.fx
    y = (pixels[:, 1] - camera.cy) * z / camera.fy
    return np.column_stack([x, y, z])


def world_T_camera(world_T_base: Pose, camera: CameraInfo) -> np.ndarray:
    """4 x 4 pose of the optical frame in the world: the base's pose, then the mount."""
    return world_T_base.matrix() @ camera.mount.matrix()


def pixels_to_world(pixels: np.ndarray, z: np.ndarray, camera: CameraInfo, world_T_base: Pose) -> np.ndarray:
    t = world_T_camera(world_T_base, camera)
    return pixels_to_optical(pixels, z, camera) @ t[:3, :3].T + t[:3, 3]


def world_to_pixels(points: np.ndarray, camera: CameraInfo, world_T_base: Pose) -> tuple[np.ndarray, np.ndarray]:
    """The inverse: (N x 2 sub-pixel (u, v), N depths along the optical axis)."""
    t = np.linalg.inv(world_T_camera(world_T_base, camera))
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3) @ t[:3, :3].T + t[:3, 3]
    z = p[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.column_stack([camera.fx * p[:, 0] / z + camera.cx, camera.fy * p[:, 1] / z + camera.cy])
    return uv, z
