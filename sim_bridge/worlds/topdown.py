"""Top-down rasters of a world: the first non-ceiling surface below each grid cell, and a spawn pick.

Ceilings are looked through (the ray goes on below them), so a mine or a roofed building shows its
floor. Used by the mesh importer (spawn, region) and by ``sge sim view``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from schemas.classes import CLASS_ID
from sim_bridge.world import World

DRIVABLE = tuple(CLASS_ID[name] for name in ("ground", "trail", "tunnel_floor", "grass"))
STEP = 0.3  # m: a height jump between neighbouring cells that a ground robot cannot take
_PEEL = 4


@dataclass
class Raster:
    xs: np.ndarray  # cell-centre x, (nx,)
    ys: np.ndarray  # cell-centre y, (ny,)
    z: np.ndarray  # (nx, ny), nan where nothing is below
    cls: np.ndarray  # (nx, ny) class ids, 0 where nothing is below
    resolution: float


def top_down(world: World, resolution: float | None = None, bounds=None, max_cells: int = 400_000) -> Raster:
    (x0, y0), (x1, y1) = (
        (world.bounds[0, :2], world.bounds[1, :2]) if bounds is None else (bounds[:2], bounds[2:])
    )
    if resolution is None:
        resolution = max(0.1, float(np.sqrt((x1 - x0) * (y1 - y0) / max_cells)))
    xs = np.arange(x0 + resolution / 2, x1, resolution)
    ys = np.arange(y0 + resolution / 2, y1, resolution)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    z_from = np.full(len(xy), world.bounds[1, 2] + 1.0)
    z = np.full(len(xy), np.nan)
    cls = np.zeros(len(xy), np.uint8)
    todo = np.arange(len(xy))
    for _ in range(_PEEL):
        hz, hc = world.surface_below(xy[todo], z_from[todo])
        hit = np.isfinite(hz)
        z[todo[hit]], cls[todo[hit]] = hz[hit], hc[hit]
        again = hit & (hc == CLASS_ID["ceiling"])
        todo, z_from = todo[again], z_from.copy()
        z_from[todo] = hz[again] - 1e-3
        if not len(todo):
            break
    return Raster(xs, ys, z.reshape(gx.shape), cls.reshape(gx.shape), resolution)


def drivable_mask(raster: Raster) -> np.ndarray:
    """Cells on a drivable class whose four neighbours are within STEP in height."""
    ok = np.isin(raster.cls, DRIVABLE) & np.isfinite(raster.z)
    z = np.where(ok, raster.z, np.nan)
    for axis in (0, 1):
        jump = ~(np.abs(np.diff(z, axis=axis)) <= STEP)  # nan (no neighbour) counts as a jump
        lo = [slice(None)] * 2
        hi = [slice(None)] * 2
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        ok[tuple(lo)] &= ~jump
        ok[tuple(hi)] &= ~jump
    return ok


def pick_spawn(world: World, raster: Raster, want_clearance: float = 1.5):
    """A cell with clearance in the largest drivable component, nearest that component's centre.

    Returns ((x, y, yaw), region [xmin, ymin, xmax, ymax]) or (None, None) when nothing is drivable."""
    ok = drivable_mask(raster)
    labels, count = ndimage.label(ok)
    if count == 0:
        return None, None
    sizes = ndimage.sum(ok, labels, index=np.arange(1, count + 1))
    component = labels == (1 + int(np.argmax(sizes)))
    clearance = ndimage.distance_transform_edt(component) * raster.resolution
    target = min(want_clearance, 0.8 * clearance.max())
    candidates = np.argwhere(clearance >= target)
    centre = np.argwhere(component).mean(axis=0)
    i, j = candidates[np.argmin(np.linalg.norm(candidates - centre, axis=1))]
    x, y = float(raster.xs[i]), float(raster.ys[j])
    yaw = _open_heading(world, x, y, float(raster.z[i, j]))
    ci, cj = np.nonzero(component)
    half = raster.resolution / 2
    region = [
        float(raster.xs[ci.min()] - half),
        float(raster.ys[cj.min()] - half),
        float(raster.xs[ci.max()] + half),
        float(raster.ys[cj.max()] + half),
    ]
    return (x, y, yaw), region


def _open_heading(world: World, x: float, y: float, z: float, headings: int = 16) -> float:
    """The heading with the longest free horizontal ray at sensor height."""
    yaws = np.arange(headings) * 2 * np.pi / headings
    directions = np.column_stack([np.cos(yaws), np.sin(yaws), np.zeros(headings)])
    ranges, _, _ = world.raycast(np.array([[x, y, z + 0.75]]), directions)
    ranges = np.where(np.isfinite(ranges), ranges, 1e9)
    return float(yaws[int(np.argmax(ranges))])
