"""An indoor floor: a long main corridor and a cross corridor, rooms on both sides of each corridor
segment, one doorway per room onto the corridor (about a quarter closed by a door panel, class
door), some doorways between neighbouring rooms, walls and a ceiling at 2.8 m, a ground floor.
"""

from __future__ import annotations

import numpy as np

from schemas.classes import CLASS_ID
from sim_bridge.world import World
from sim_bridge.worlds.builder import MeshBuilder

WALL_T = 0.15
DOOR_W = 1.0
DOOR_H = 2.1


def make_indoor(
    seed: int = 0,
    length: float = 48.0,
    room_depth: float = 7.0,
    corridor: float = 2.5,
    height: float = 2.8,
    closed_share: float = 0.25,
) -> World:
    rng = np.random.default_rng(seed)
    half_x, half_c = length / 2, corridor / 2
    half_y = half_c + room_depth
    cross_x = float(np.round(rng.uniform(-0.25, 0.25) * length))
    builder = MeshBuilder()
    floor_ids = lambda cx, cy: np.full(cx.shape, CLASS_ID["ground"], np.uint8)  # noqa: E731
    xs = np.arange(-half_x, half_x + 1e-9, 1.0)
    ys = np.unique(np.concatenate([np.arange(-half_y, half_y + 1e-9, 1.0), [half_y]]))
    builder.grid(xs, ys, lambda x, y: np.zeros_like(x), floor_ids)
    ceiling_ids = lambda cx, cy: np.full(cx.shape, CLASS_ID["ceiling"], np.uint8)  # noqa: E731
    builder.grid(
        np.unique(np.append(xs[:: max(1, len(xs) // 8)], half_x)),
        [-half_y, 0.0, half_y],
        lambda x, y: np.full_like(x, height),
        ceiling_ids,
        down=True,
    )
    # outer walls, their inner faces on the floor's edge; walls poke through the ceiling so that
    # a top-down view sees them
    t = WALL_T
    top = height + 0.1
    builder.box(-half_x - t, -half_y - t, half_x + t, -half_y, 0.0, top, "wall")
    builder.box(-half_x - t, half_y, half_x + t, half_y + t, 0.0, top, "wall")
    builder.box(-half_x - t, -half_y, -half_x, half_y, 0.0, top, "wall")
    builder.box(half_x, -half_y, half_x + t, half_y, 0.0, top, "wall")
    rooms, doors = [], []
    wings = [(-half_x, cross_x - half_c), (cross_x + half_c, half_x)]
    for x0, x1 in wings:
        bounds = _room_bounds(rng, x0, x1)
        for side in (-1, 1):
            rooms += _add_rooms(builder, rng, bounds, side, half_c, half_y, top, closed_share, doors)
    # the cross corridor's walls separate it from the rooms next to it
    for x in (cross_x - half_c, cross_x + half_c):
        for side in (-1, 1):
            builder.wall((x, side * half_c), (x, side * half_y), t, 0.0, top)
    meta = {
        "classes": ["ground", "wall", "door", "ceiling"],
        "region": [-half_x, -half_y, half_x, half_y],
        "height": height,
        "corridors": [
            [-half_x, -half_c, half_x, half_c],
            [cross_x - half_c, -half_y, cross_x + half_c, half_y],
        ],
        "rooms": rooms,
        "doors": doors,
    }
    return builder.build("indoor", (-half_x + 2.0, 0.0, 0.0), seed, meta)


def _room_bounds(rng: np.random.Generator, x0: float, x1: float) -> list[float]:
    """Partition [x0, x1] into rooms 4-7 m wide (the last up to 8 m, or more where a door would not fit)."""
    cuts = [x0]
    while x1 - cuts[-1] > 8.0:
        cuts.append(cuts[-1] + float(np.round(rng.uniform(4.0, 7.0) * 2) / 2))
    if x1 - cuts[-1] < DOOR_W + 0.8 and len(cuts) > 1:
        cuts.pop()  # too narrow for its door: part of the room before it
    cuts.append(x1)
    return cuts


def _add_rooms(builder, rng, bounds, side, half_c, half_y, height, closed_share, doors) -> list[list[float]]:
    """Rooms on one side (side = +1 north, -1 south) of a corridor segment."""
    rooms = []
    y_wall = side * half_c
    for k, (x0, x1) in enumerate(zip(bounds[:-1], bounds[1:], strict=True)):
        start = float(rng.uniform(0.4, x1 - x0 - DOOR_W - 0.4))
        closed = bool(rng.random() < closed_share)
        builder.wall_with_openings(
            (x0, y_wall), (x1, y_wall), WALL_T, 0.0, height, [(start, start + DOOR_W)], DOOR_H
        )
        if closed:
            builder.wall(
                (x0 + start, y_wall), (x0 + start + DOOR_W, y_wall), 0.05, 0.0, DOOR_H - 0.05, "door"
            )
        doors.append([x0 + start + DOOR_W / 2, y_wall, float(closed)])
        if k > 0:  # the wall shared with the previous room, sometimes with a doorway
            gaps = []
            if rng.random() < 0.35:
                at = float(rng.uniform(0.5, half_y - half_c - DOOR_W - 0.5))
                gaps = [(at, at + DOOR_W)]
            builder.wall_with_openings((x0, y_wall), (x0, side * half_y), WALL_T, 0.0, height, gaps, DOOR_H)
        lo, hi = sorted((y_wall, side * half_y))
        rooms.append([float(x0), float(lo), float(x1), float(hi)])
    return rooms
