"""The straight approach to a sampled pixel, checked in the label image.

A flat hazard (mud, water) is invisible to a geometric navigation stack, so a waypoint beyond one is
driven to straight across it. The ground strip from the robot to the waypoint, as wide as the vehicle,
is laid on the waypoint's height in the base frame and projected into the image; a waypoint whose strip
shows a hazard class is not proposed. Parts of the strip outside the image (under the camera, or off its
sides) cannot be checked and pass; an occluder in front of the strip hides it, as it hides the hazard.
"""

from __future__ import annotations

import numpy as np

from schemas import CameraInfo
from services.sampler.projection import pixels_to_optical

LANES = (-1.0, 0.0, 1.0)  # the strip's left edge, centre line and right edge, in half widths


def approach_crosses(labels: np.ndarray, pixels: np.ndarray, z: np.ndarray, camera: CameraInfo,
                     hazard: np.ndarray, half_width: float, step: float = 0.25) -> np.ndarray:
    """Per candidate, True when its approach strip shows a class with ``hazard[id]`` set (a (256,) bool
    table). ``pixels`` (N x 2 (u, v)) and ``z`` (N depths) are the candidates as sampled."""
    out = np.zeros(len(z), bool)
    if not hazard.any() or len(z) == 0:
        return out
    mount = camera.mount.matrix()  # base_link -> optical
    goals = pixels_to_optical(pixels, z, camera) @ mount[:3, :3].T + mount[:3, 3]  # in the base frame
    to_optical = np.linalg.inv(mount)
    h, w = labels.shape
    for i, goal in enumerate(goals):
        run = float(np.hypot(goal[0], goal[1]))
        if run < step:
            continue
        s = np.linspace(0.0, 1.0, int(np.ceil(run / step)) + 1)[:, None]
        centre = np.column_stack([s[:, 0] * goal[0], s[:, 0] * goal[1], np.full(len(s), goal[2])])
        side = np.array([-goal[1], goal[0], 0.0]) / run * half_width
        strip = np.concatenate([centre + lane * side for lane in LANES])
        p = strip @ to_optical[:3, :3].T + to_optical[:3, 3]
        p = p[p[:, 2] > camera.depth_min]
        u = np.floor(camera.fx * p[:, 0] / p[:, 2] + camera.cx + 0.5).astype(np.int64)
        v = np.floor(camera.fy * p[:, 1] / p[:, 2] + camera.cy + 0.5).astype(np.int64)
        seen = (u >= 0) & (u < w) & (v >= 0) & (v < h)
        out[i] = bool(hazard[labels[v[seen], u[seen]]].any())
    return out
