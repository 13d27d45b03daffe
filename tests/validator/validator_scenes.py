"""Synthetic registered scans: dense returns on a height field, boxes standing on it."""

import numpy as np


def surface(height, extent=12.0, step=0.05, centre=(0.0, 0.0)):
    a = np.arange(-extent, extent, step)
    x, y = np.meshgrid(a + centre[0], a + centre[1])
    x, y = x.ravel(), y.ravel()
    return np.stack([x, y, height(x, y)], axis=1)


def flat(extent=12.0, z=0.0, centre=(0.0, 0.0)):
    return surface(lambda x, y: np.full_like(x, z), extent, centre=centre)


def ramp(degrees, start=2.0, extent=12.0):
    """Flat for x < start, then rising along +x at ``degrees``."""
    slope = np.tan(np.radians(degrees))
    return surface(lambda x, y: np.maximum(x - start, 0.0) * slope, extent)


def with_box(ground, cx, cy, side, height, step=0.05):
    """Ground without the returns under the box, plus the box's top and four sides."""
    half = side / 2
    under = (np.abs(ground[:, 0] - cx) < half) & (np.abs(ground[:, 1] - cy) < half)
    a = np.arange(-half, half + 1e-9, step)
    tx, ty = np.meshgrid(a, a)
    top = np.stack([tx.ravel() + cx, ty.ravel() + cy, np.full(tx.size, height)], axis=1)
    s, z = np.meshgrid(a, np.arange(0.0, height, step))
    s, z = s.ravel(), z.ravel()
    sides = np.vstack(
        [
            np.stack([cx + s, np.full_like(s, cy - half), z], 1),
            np.stack([cx + s, np.full_like(s, cy + half), z], 1),
            np.stack([np.full_like(s, cx - half), cy + s, z], 1),
            np.stack([np.full_like(s, cx + half), cy + s, z], 1),
        ]
    )
    return np.vstack([ground[~under], top, sides])
