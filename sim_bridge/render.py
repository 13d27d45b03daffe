"""Camera image synthesis: sparse ray casting with exact plane fill-in, and shading.

Tracing: every second pixel in both directions is cast. A pixel between samples that all hit the same
plane group (coplanar faces of one class) takes the exact intersection of its own ray with that plane;
between samples that all miss, it misses; anywhere else (edges, corners) it is cast. This is exact on
planar surfaces and only loses occluders thinner than two pixels. Per-channel 1-D arrays throughout:
numpy is several times slower on (N, 3) rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.classes import CLASSES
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
MISS = -1


@dataclass(frozen=True)
class SparsePattern:
    samples: np.ndarray  # flat indices of the pixels always cast
    between: np.ndarray  # flat indices of the others
    neighbours: tuple[np.ndarray, ...]  # four arrays: flat index of each sample around each ``between`` pixel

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
        return cls(flat[sample], flat[~sample], tuple(c.astype(np.intp) for c in corners))


def trace(world: World, origin: np.ndarray, dirs: np.ndarray, dirs_soa, max_range: float,
          pattern: SparsePattern | None):
    """(range float32, plane group int32 or MISS) per ray; ``pattern`` None casts every ray."""
    planes = world.planes
    if pattern is None:
        ranges, faces = world.cast(origin, dirs, max_range)
        return ranges, np.where(faces >= 0, planes.face_group[np.maximum(faces, 0)], MISS).astype(np.int32)
    ranges = np.full(len(dirs), np.inf, np.float32)
    group = np.full(len(dirs), MISS, np.int32)
    _cast_into(world, origin, dirs, pattern.samples, max_range, ranges, group)
    a, b, c, d = (np.take(group, k) for k in pattern.neighbours)
    same = (a == b) & (a == c) & (a == d)
    plane = same & (a >= 0)
    plane[plane] = np.take(planes.valid, a[plane])
    idx, g = pattern.between[plane], a[plane]
    local = (np.asarray(origin, float) - world._offset).astype(np.float32)
    nx, ny, nz = (np.take(n, g) for n in planes.normal)
    along = nx * np.take(dirs_soa[0], idx) + ny * np.take(dirs_soa[1], idx) + nz * np.take(dirs_soa[2], idx)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (np.take(planes.offset, g) - (nx * local[0] + ny * local[1] + nz * local[2])) / along
    exact = (np.abs(along) > 1e-3) & (t > 0) & (t <= max_range)
    ranges[idx[exact]], group[idx[exact]] = t[exact], g[exact]
    undecided = ~same
    undecided[np.nonzero(plane)[0][~exact]] = True
    _cast_into(world, origin, dirs, pattern.between[undecided], max_range, ranges, group)
    return ranges, group


def _cast_into(world: World, origin, dirs, idx, max_range, ranges, group) -> None:
    r, f = world.cast(origin, dirs[idx], max_range)
    ranges[idx] = r
    group[idx] = np.where(f >= 0, np.take(world.planes.face_group, np.maximum(f, 0)), MISS)


def _hash(i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
    """A well-mixed int32 per integer lattice cell: texture fixed to the world, not to the pixel."""
    h = i * np.int32(-1640531535) ^ j * np.int32(805459861) ^ k * np.int32(1274126177)
    h ^= h >> 13
    h *= np.int32(-2048144789)
    h ^= h >> 16
    return h


def _unit(h: np.ndarray, shift: int = 0) -> np.ndarray:
    """16 bits of a hash as a value in [-0.5, 0.5)."""
    return ((h >> shift) & 0xFFFF).astype(np.float32) * np.float32(1 / 65536.0) - np.float32(0.5)


def sky(dirs_z: np.ndarray) -> np.ndarray:
    """(3, N) sky colour per ray: horizon haze fading to blue overhead."""
    t = np.clip(dirs_z * 2 + 0.3, 0, 1)
    return SKY_HAZE[:, None] + t[None, :] * (PALETTE_RGB[0] - SKY_HAZE)[:, None]


def _group_colours(world: World, origin) -> np.ndarray:
    """(3, G): per plane group, its class colour under Lambert light on the side the camera sees."""
    planes = world.planes
    local = (np.asarray(origin, float) - world._offset).astype(np.float32)
    n = planes.normal
    cos_sun = n[0] * SUN[0] + n[1] * SUN[1] + n[2] * SUN[2]
    camera_side = n[0] * local[0] + n[1] * local[1] + n[2] * local[2] >= planes.offset
    lambert = 0.4 + 0.6 * np.maximum(0, np.where(camera_side, cos_sun, -cos_sun))
    return PALETTE_RGB[planes.cls].T * lambert[None, :]


def shade(world: World, origin, dirs_soa, ranges, group, sky_rgb, noise_sigma: float, noise):
    """((N, 3) uint8, (N,) labels): class colour × Lambert × world-fixed texture, a little haze; sky elsewhere."""
    planes = world.planes
    hit = group >= 0
    g = np.where(hit, group, 0)
    r = np.where(hit, ranges, np.float32(0))
    cls = np.where(hit, np.take(planes.cls, g), np.uint8(0))
    o = np.asarray(origin, np.float32) * np.float32(12) + np.float32(0.5)
    # world-fixed lattice of 1/12 m, shifted half a cell off the metre grid where floors and walls lie
    fine = [np.floor(o[k] + dirs_soa[k] * (r * np.float32(12))).astype(np.int32) for k in range(3)]
    coarse = _hash(*(f >> 3 for f in fine))  # cells of 2/3 m
    tone = 1 + np.take(GRAIN_AMP, cls) * _unit(_hash(*fine)) + np.take(BLOTCH_AMP, cls) * _unit(coarse)
    colour = np.take(_group_colours(world, origin), g, axis=1) * tone  # np.take: 4x faster than [:, g]
    colour[1] *= 1 + 0.12 * _unit(coarse, 16)
    clear = np.exp(np.where(hit, ranges, np.float32(np.inf)) * np.float32(-1 / HAZE_M))  # misses: 0, sky only
    rgb = sky_rgb + clear * (colour - sky_rgb)
    if noise is not None and noise_sigma > 0:
        rgb += noise.normal(rgb.size).reshape(rgb.shape) * np.float32(noise_sigma)
    return np.ascontiguousarray(np.clip(rgb, 0, 255, out=rgb).astype(np.uint8).T), cls
