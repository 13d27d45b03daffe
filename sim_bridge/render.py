"""Camera image synthesis: sparse ray casting with exact plane fill-in, and shading.

Tracing: every second pixel in both directions is cast. A pixel between samples that all hit the same
plane group (coplanar faces of one class) takes the exact intersection of its own ray with that plane;
between samples that all miss, it misses; anywhere else (edges, corners) it is cast. This is exact on
planar surfaces and only loses occluders thinner than two pixels. The per-pixel work runs in sim_bridge.kernels.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from schemas.classes import CLASSES
from sim_bridge import kernels
from sim_bridge.world import World

try:
    from sim_bridge.palette import palette_array

    PALETTE_RGB = palette_array().astype(np.float32)
except ImportError:  # the palette is the world helper's; grey shades still keep classes apart
    PALETTE_RGB = np.linspace(60, 220, len(CLASSES))[:, None].repeat(3, axis=1).astype(np.float32)

SKY_HAZE = np.float32([200, 215, 235])  # horizon colour, and what distance fades towards
SUN = (np.float32([0.35, 0.25, 0.9]) / np.float32(np.linalg.norm([0.35, 0.25, 0.9]))).astype(np.float32)
HAZE_M = np.float32(150.0)
# Texture strength per class: fine grain and coarse blotches (vegetation busy, walls calm).
GRAIN = {"grass": 0.35, "vegetation": 0.45, "mud": 0.3, "trail": 0.25, "rock": 0.3, "tree_trunk": 0.3}
BLOTCH = {"grass": 0.3, "vegetation": 0.35, "mud": 0.4, "trail": 0.2, "ground": 0.2, "tunnel_floor": 0.3}
GRAIN_AMP = np.float32([GRAIN.get(c, 0.12) for c in CLASSES])
BLOTCH_AMP = np.float32([BLOTCH.get(c, 0.12) for c in CLASSES])
MISS = kernels.MISS


@dataclass(frozen=True)
class Look:
    """How the world looks: class colours, texture strength, sun, sky and haze. The default is the
    simulator's; a segmentation data set draws others so a model does not learn one texture."""

    palette: np.ndarray = field(default_factory=lambda: PALETTE_RGB)  # (classes, 3) float32
    grain: np.ndarray = field(default_factory=lambda: GRAIN_AMP)
    blotch: np.ndarray = field(default_factory=lambda: BLOTCH_AMP)
    sun: np.ndarray = field(default_factory=lambda: SUN)  # unit vector towards the sun
    haze_m: float = float(HAZE_M)
    sky_haze: np.ndarray = field(default_factory=lambda: SKY_HAZE)


DEFAULT_LOOK = Look()


def random_look(rng: np.random.Generator) -> Look:
    """Another plausible look: each class's hue, saturation and brightness moved (not so far that one
    class takes another's colour), a white balance, texture strength, sun height and heading, sky, haze."""
    hsv = cv2.cvtColor(PALETTE_RGB.astype(np.uint8)[None], cv2.COLOR_RGB2HSV).astype(np.float32)[0]
    n = len(hsv)
    hsv[:, 0] = (hsv[:, 0] + rng.uniform(-6, 6, n)) % 180  # OpenCV hue: 2 degrees a step
    hsv[:, 1] = np.clip(hsv[:, 1] * rng.uniform(0.75, 1.25, n), 0, 255)
    hsv[:, 2] = np.clip(hsv[:, 2] * rng.uniform(0.8, 1.2, n), 0, 255)
    rgb = cv2.cvtColor(hsv.astype(np.uint8)[None], cv2.COLOR_HSV2RGB)[0].astype(np.float32)
    palette = np.clip(rgb * rng.uniform(0.9, 1.1, 3), 0, 255).astype(np.float32)
    elevation, heading = rng.uniform(np.deg2rad(15), np.deg2rad(85)), rng.uniform(0, 2 * np.pi)
    sun = np.float32([np.cos(elevation) * np.cos(heading), np.cos(elevation) * np.sin(heading), np.sin(elevation)])
    sky = np.clip(SKY_HAZE + rng.uniform(-25, 15, 3), 0, 255).astype(np.float32)
    return Look(palette=palette, grain=(GRAIN_AMP * rng.uniform(0.5, 1.6)).astype(np.float32),
                blotch=(BLOTCH_AMP * rng.uniform(0.5, 1.6)).astype(np.float32), sun=sun,
                haze_m=float(rng.uniform(60, 300)), sky_haze=sky)


@dataclass(frozen=True)
class SparsePattern:
    samples: np.ndarray  # flat indices of the pixels always cast
    between: np.ndarray  # flat indices of the others
    corners: np.ndarray  # (len(between), 4) flat indices of the samples around each ``between`` pixel

    @classmethod
    def for_image(cls, width: int, height: int) -> SparsePattern:
        cols = np.unique(np.r_[np.arange(0, width, 2), width - 1])
        rows = np.unique(np.r_[np.arange(0, height, 2), height - 1])
        is_col, is_row = np.isin(np.arange(width), cols), np.isin(np.arange(height), rows)
        v, u = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
        sample = is_row[v] & is_col[u]
        bu, bv = u[~sample], v[~sample]
        left, right = np.where(is_col[bu], bu, bu - 1), np.where(is_col[bu], bu, bu + 1)
        up, down = np.where(is_row[bv], bv, bv - 1), np.where(is_row[bv], bv, bv + 1)
        corners = (up * width + left, up * width + right, down * width + left, down * width + right)
        flat = v * width + u
        return cls(flat[sample], flat[~sample], np.ascontiguousarray(np.column_stack(corners)))


def trace(world: World, origin: np.ndarray, dirs: np.ndarray, max_range: float, pattern: SparsePattern | None):
    """(range float32, plane group int32 or MISS) per ray; ``pattern`` None casts every ray."""
    planes = world.planes
    if pattern is None or len(world.mesh.faces) == 0:
        ranges, faces = world.cast(origin, dirs, max_range)
        return ranges, np.where(faces >= 0, np.take(planes.face_group, np.maximum(faces, 0)), MISS).astype(np.int32)
    ranges = np.full(len(dirs), np.inf, np.float32)
    group = np.full(len(dirs), MISS, np.int32)
    local = (np.asarray(origin, float) - world._offset).astype(np.float32).reshape(1, 3)
    kernels.trace_sparse(world.scene.handle, local, dirs, np.float32(max_range), pattern.samples, pattern.corners,
                         pattern.between, planes.face_group, planes.valid, *planes.normal, planes.offset, ranges, group)
    return ranges, group


def shade(world: World, origin, dirs, ranges, group, noise: np.ndarray, noise_sigma: float, look: Look = DEFAULT_LOOK):
    """((N, 3) uint8 colour, (N,) uint8 labels); ``noise``: 3N standard normal draws (zeros for none)."""
    planes = world.planes
    rgb = np.empty((len(ranges), 3), np.uint8)
    labels = np.empty(len(ranges), np.uint8)
    local = (np.asarray(origin, float) - world._offset).astype(np.float32)
    kernels.shade(dirs, ranges, group, np.asarray(origin, np.float64), local, *planes.normal, planes.offset, planes.cls,
                  look.palette, look.grain, look.blotch, look.sun, np.float32(look.haze_m), look.sky_haze, noise,
                  np.float32(noise_sigma), rgb, labels)
    return rgb, labels
