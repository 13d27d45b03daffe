"""An analytic test world: a flat square floor inside 2 m walls, optional interior wall and mud patch.

The inner faces of the outer walls lie exactly at x, y = ±size/2, so ranges to them are known.
"""

from __future__ import annotations

import numpy as np

from schemas.classes import CLASS_ID
from sim_bridge.world import World
from sim_bridge.worlds.builder import MeshBuilder


def make_box(
    seed: int = 0,
    size: float = 20.0,
    wall_height: float = 2.0,
    wall_thickness: float = 0.2,
    interior_wall: bool | tuple[float, float, float, float] = False,
    mud: bool | tuple[float, float, float, float] = False,
    cell: float = 1.0,
    spawn: tuple[float, float, float] | None = None,
) -> World:
    """``interior_wall``: True or (x0, y0, x1, y1) segment, centred slab of ``wall_thickness``.
    ``mud``: True or (xmin, ymin, xmax, ymax); flat, same height as the ground, class "mud"."""
    half = size / 2
    if interior_wall is True:
        interior_wall = (0.0, -half, 0.0, half - 4.0)  # along x = 0, a 4 m gap at the +y end
    if mud is True:
        mud = (2.0, -6.0, 6.0, -2.0)
    builder = MeshBuilder()
    builder.grid(*_floor_lines(half, cell, mud), lambda x, y: np.zeros_like(x), _floor_classes(mud))
    t, h = wall_thickness, wall_height
    builder.box(-half - t, -half - t, half + t, -half, 0.0, h, "wall")
    builder.box(-half - t, half, half + t, half + t, 0.0, h, "wall")
    builder.box(-half - t, -half, -half, half, 0.0, h, "wall")
    builder.box(half, -half, half + t, half, 0.0, h, "wall")
    if interior_wall:
        x0, y0, x1, y1 = interior_wall
        builder.wall((x0, y0), (x1, y1), t, 0.0, h)
    classes = ["ground", "wall"] + (["mud"] if mud else [])
    meta = {
        "classes": classes,
        "region": [-half, -half, half, half],
        "size": size,
        "wall_height": h,
        "interior_wall": list(interior_wall) if interior_wall else None,
        "mud": list(mud) if mud else None,
    }
    start = spawn if spawn is not None else (-half / 2, -half / 2, 0.0)
    return builder.build("box", start, seed, meta)


def _floor_lines(half: float, cell: float, mud) -> tuple[np.ndarray, np.ndarray]:
    n = max(1, int(round(2 * half / cell)))
    xs = np.linspace(-half, half, n + 1)
    ys = xs.copy()
    if mud:  # grid lines on the patch edges so its border is exact
        xs = np.unique(np.concatenate([xs, [mud[0], mud[2]]]))
        ys = np.unique(np.concatenate([ys, [mud[1], mud[3]]]))
    return xs, ys


def _floor_classes(mud):
    def classify(cx: np.ndarray, cy: np.ndarray) -> np.ndarray:
        ids = np.full(cx.shape, CLASS_ID["ground"], np.uint8)
        if mud:
            inside = (cx > mud[0]) & (cx < mud[2]) & (cy > mud[1]) & (cy < mud[3])
            ids[inside] = CLASS_ID["mud"]
        return ids

    return classify
