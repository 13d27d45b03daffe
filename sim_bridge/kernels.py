"""Per-pixel loops of the camera, compiled with numba: one pass over the image instead of ~100 numpy passes.

Compiled on first use and cached next to this file (``cache=True``); deterministic like the numpy code.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from sim_bridge import embree

MISS = -1
MASK32 = np.uint64(0xFFFFFFFF)


@njit(cache=True, nogil=True)
def fill_between(group, ranges, corners, between, valid, nx, ny, nz, offset, dirs, local, max_range):
    """Pixels between samples on one plane group take their exact ray-plane hit; between misses, a miss.
    Returns the pixels that still need a ray (the samples around them disagree)."""
    undecided = np.empty(len(between), np.int64)
    count = 0
    for i in range(len(between)):
        a = group[corners[i, 0]]
        same = a == group[corners[i, 1]] and a == group[corners[i, 2]] and a == group[corners[i, 3]]
        p = between[i]
        if same and a == MISS:
            continue
        if same and valid[a]:
            along = nx[a] * dirs[p, 0] + ny[a] * dirs[p, 1] + nz[a] * dirs[p, 2]
            if abs(along) > 1e-3:
                t = (offset[a] - (nx[a] * local[0] + ny[a] * local[1] + nz[a] * local[2])) / along
                if t > 0 and t <= max_range:
                    ranges[p] = t
                    group[p] = a
                    continue
        undecided[count] = p
        count += 1
    return undecided[:count]


@njit(cache=True, nogil=True)
def trace_sparse(scene, origin, dirs, max_range, samples, corners, between, face_group, valid, nx, ny, nz, offset,
                 ranges, group):
    """The sparse trace in one pass: cast the samples, fill the pixels between them, cast what is left.
    ``origin``: (1, 3) float32 in the scene's frame; ``ranges``/``group`` come in as (inf, MISS)."""
    faces = np.empty(len(ranges), np.int32)
    limit = np.full(1, max_range, np.float32)
    embree.cast_into(scene, origin, dirs, limit, samples, ranges, faces)
    _to_groups(samples, faces, face_group, group)
    undecided = fill_between(group, ranges, corners, between, valid, nx, ny, nz, offset, dirs, origin[0], max_range)
    embree.cast_into(scene, origin, dirs, limit, undecided, ranges, faces)
    _to_groups(undecided, faces, face_group, group)


@njit(cache=True, nogil=True)
def _to_groups(idx, faces, face_group, group):
    for i in idx:
        group[i] = face_group[faces[i]] if faces[i] >= 0 else MISS


@njit(cache=True)
def _hash(i, j, k):
    """A well-mixed 32-bit value per integer lattice cell (texture fixed to the world)."""
    h = (np.uint64(i & 0xFFFFFFFF) * np.uint64(2654435761)) & MASK32
    h ^= (np.uint64(j & 0xFFFFFFFF) * np.uint64(805459861)) & MASK32
    h ^= (np.uint64(k & 0xFFFFFFFF) * np.uint64(1274126177)) & MASK32
    h ^= h >> np.uint64(13)
    h = (h * np.uint64(2246822519)) & MASK32
    h ^= h >> np.uint64(16)
    return h


@njit(cache=True)
def _unit(h, shift):
    """16 bits of a hash as a value in [-0.5, 0.5)."""
    return ((h >> np.uint64(shift)) & np.uint64(0xFFFF)) / 65536.0 - 0.5


@njit(cache=True, nogil=True, fastmath={"contract", "arcp", "afn", "reassoc"})  # inf and NaN kept exact
def shade(dirs, ranges, group, origin, local, nx, ny, nz, offset, group_cls, palette, grain_amp, blotch_amp,
          sun, haze_m, sky_haze, noise, noise_sigma, rgb, labels):
    """Colour and label of every pixel: class colour × Lambert light on the side the camera sees ×
    world-fixed texture (a fine grain and coarse blotches, on a 1/12 m lattice shifted half a cell off the
    metre grid where floors and walls lie), faded into the sky colour with distance."""
    for p in range(len(ranges)):
        dz = dirs[p, 2]
        st = min(max(dz * 2.0 + 0.3, 0.0), 1.0)
        g = group[p]
        if g < 0:
            labels[p] = 0
            for c in range(3):
                sky = sky_haze[c] + st * (palette[0, c] - sky_haze[c])
                rgb[p, c] = min(max(sky + noise[3 * p + c] * noise_sigma, 0.0), 255.0)
            continue
        cls = group_cls[g]
        labels[p] = cls
        cos_sun = nx[g] * sun[0] + ny[g] * sun[1] + nz[g] * sun[2]
        if nx[g] * local[0] + ny[g] * local[1] + nz[g] * local[2] < offset[g]:
            cos_sun = -cos_sun  # the camera sees the face's back
        lambert = 0.4 + 0.6 * max(cos_sun, 0.0)
        r = ranges[p]
        fi = np.int64(np.floor((origin[0] + dirs[p, 0] * r) * 12.0 + 0.5))
        fj = np.int64(np.floor((origin[1] + dirs[p, 1] * r) * 12.0 + 0.5))
        fk = np.int64(np.floor((origin[2] + dz * r) * 12.0 + 0.5))
        coarse = _hash(fi >> 3, fj >> 3, fk >> 3)
        tone = (1.0 + grain_amp[cls] * _unit(_hash(fi, fj, fk), 0) + blotch_amp[cls] * _unit(coarse, 0)) * lambert
        clear = np.exp(-r / haze_m)
        for c in range(3):
            colour = palette[cls, c] * tone
            if c == 1:
                colour *= 1.0 + 0.12 * _unit(coarse, 16)
            sky = sky_haze[c] + st * (palette[0, c] - sky_haze[c])
            value = sky + clear * (colour - sky) + noise[3 * p + c] * noise_sigma
            rgb[p, c] = min(max(value, 0.0), 255.0)


@njit(cache=True, nogil=True)
def depth(ranges, group, dirs_z, noise, dropout_draw, rel_sigma, dropout, depth_min, depth_max, out):
    """Depth along the optical axis with relative noise and random dropout; 0 where there is no return."""
    for p in range(len(ranges)):
        z = 0.0
        if group[p] >= 0 and dropout_draw[p] >= dropout:
            z = ranges[p] * dirs_z[p] * (1.0 + noise[p] * rel_sigma)
            if z < depth_min or z > depth_max:
                z = 0.0
        out[p] = z


@njit(cache=True, nogil=True)
def lidar_returns(ranges, faces, dirs, dirs_world, origins, noise, sigma, min_range, max_range, face_class, ray_time):
    """Noisy returns within range: points in the lidar frame, time, points in the world, class, ray index.
    ``origins``: one row for every ray, or one per ray."""
    n = 0
    for i in range(len(ranges)):
        r = ranges[i] + noise[i] * sigma
        if faces[i] >= 0 and r >= min_range and r <= max_range:
            n += 1
    points = np.empty((n, 3), np.float32)
    world = np.empty((n, 3), np.float64)
    time = np.empty(n, np.float32)
    classes = np.empty(n, np.uint8)
    ray = np.empty(n, np.int64)
    one = origins.shape[0] == 1
    k = 0
    for i in range(len(ranges)):
        r = ranges[i] + noise[i] * sigma
        if faces[i] >= 0 and r >= min_range and r <= max_range:
            o = 0 if one else i
            for c in range(3):
                points[k, c] = dirs[i, c] * r
                world[k, c] = origins[o, c] + dirs_world[i, c] * np.float64(r)
            time[k] = ray_time[i]
            classes[k] = face_class[faces[i]]
            ray[k] = i
            k += 1
    return points, time, world, classes, ray


@njit(cache=True, nogil=True)
def rotate(v, r):
    """v @ r.T for (N, 3) float32 rows."""
    out = np.empty(v.shape, np.float32)
    for i in range(v.shape[0]):
        for k in range(3):
            out[i, k] = r[k, 0] * v[i, 0] + r[k, 1] * v[i, 1] + r[k, 2] * v[i, 2]
    return out
