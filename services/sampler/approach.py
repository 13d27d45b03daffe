"""The straight approach to a sampled pixel, checked in the label image.

A flat hazard (mud, water) is invisible to a geometric navigation stack, so a waypoint beyond one is
driven to straight across it. The ground strip from the robot to the waypoint, as wide as the vehicle,
is laid on the waypoint's height in the base frame and projected into the image; a waypoint whose strip
shows a hazard class is not proposed. Parts of the strip outside the image (under the camera, or off its
sides) cannot be checked and pass; an occluder in front of the strip hides it, as it hides the hazard.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from schemas import CameraInfo
from services.sampler.projection import pixels_to_optical

LANES = (-1.0, 0.0, 1.0)  # the strip's left edge, centre line and right edge, in half widths


def approach_crosses(labels: np.ndarray, pixels: np.ndarray, z: np.ndarray, camera: CameraInfo,
                     hazard: np.ndarray, half_width: float, step: float = 0.25) -> np.ndarray:
    """Per candidate, True when its approach strip shows a class with ``hazard[id]`` set (a (256,) bool
    table). ``pixels`` (N x 2 (u, v)) and ``z`` (N depths) are the candidates as sampled."""
    if not hazard.any() or len(z) == 0:
        return np.zeros(len(z), bool)
    mount = camera.mount.matrix()  # base_link -> optical
    goals = pixels_to_optical(pixels, z, camera) @ mount[:3, :3].T + mount[:3, 3]  # (N, 3) in the base frame
    intrinsics = np.array([camera.fx, camera.fy, camera.cx, camera.cy, camera.depth_min])
    return _strips(labels, goals, np.linalg.inv(mount), intrinsics, hazard, float(half_width), float(step))


@njit(cache=True)
def _strips(labels, goals, to_optical, intrinsics, hazard, half_width, step):
    fx, fy, cx, cy, near = intrinsics
    h, w = labels.shape
    out = np.zeros(len(goals), np.bool_)
    for i in range(len(goals)):
        gx, gy, gz = goals[i]
        run = np.hypot(gx, gy)
        if run < step:
            continue
        stations = int(np.ceil(run / step)) + 1
        sx, sy = -gy / run * half_width, gx / run * half_width
        for k in range(stations):
            f = k / (stations - 1)
            for lane in LANES:
                bx, by = f * gx + lane * sx, f * gy + lane * sy
                x = to_optical[0, 0] * bx + to_optical[0, 1] * by + to_optical[0, 2] * gz + to_optical[0, 3]
                y = to_optical[1, 0] * bx + to_optical[1, 1] * by + to_optical[1, 2] * gz + to_optical[1, 3]
                d = to_optical[2, 0] * bx + to_optical[2, 1] * by + to_optical[2, 2] * gz + to_optical[2, 3]
                if d <= near:
                    continue
                u, v = np.floor(fx * x / d + cx + 0.5), np.floor(fy * y / d + cy + 0.5)
                if 0 <= u < w and 0 <= v < h and hazard[labels[int(v), int(u)]]:
                    out[i] = True
                    break
            if out[i]:
                break
    return out
