"""A campus: two crossing roads, lawns, footpaths (class trail) to building doorways, buildings with
an interior wall and roof, trees, signs, and a raised plateau in the east reached by a ramp.

The east-west road climbs the ramp (x from RAMP_X0 to PLATEAU_X); elsewhere a parapet wall
guards the plateau edge. A hedge rings the whole campus.
"""

from __future__ import annotations

import numpy as np

from schemas.classes import CLASS_ID
from sim_bridge.world import World
from sim_bridge.worlds.builder import MeshBuilder
from sim_bridge.worlds.campus_parts import Rect, add_building, add_sign, in_any

HALF = 50.0
RAMP_X0, PLATEAU_X = 10.0, 22.0
ROAD_HALF = 3.5
PARAPET = 0.3


def make_campus(seed: int = 0, plateau_height: float = 2.0, trees: int = 40, signs: int = 8) -> World:
    rng = np.random.default_rng(seed)
    road_y = float(np.round(rng.uniform(-8, 8) * 2) / 2)
    road_x = float(np.round(rng.uniform(-28, -14) * 2) / 2)
    h = plateau_height

    def ground_z(x, y):
        x = np.asarray(x, float)
        on_ramp = (x > RAMP_X0) & (x < PLATEAU_X) & (np.abs(np.asarray(y) - road_y) <= ROAD_HALF)
        return np.where(x >= PLATEAU_X, h, np.where(on_ramp, h * (x - RAMP_X0) / (PLATEAU_X - RAMP_X0), 0.0))

    roads = [
        Rect(-HALF, road_y - ROAD_HALF, HALF, road_y + ROAD_HALF),
        Rect(road_x - ROAD_HALF, -HALF, road_x + ROAD_HALF, HALF),
    ]
    blocks = _blocks(road_x, road_y)
    builder = MeshBuilder()
    buildings, paths = [], []
    for block in blocks:
        if rng.random() < 0.15:
            continue
        footprint, door_path = _place_building(block, road_y, rng)
        z = float(ground_z(footprint.cx, footprint.cy))
        add_building(builder, footprint, z, door_side="S" if footprint.cy > road_y else "N", rng=rng)
        buildings.append(footprint)
        paths += [door_path, _lawn_path(block, footprint, road_y, rng)]
    paths = [p for p in paths if p is not None]
    _add_ground(builder, road_y, h, roads, paths, buildings, ground_z)
    _add_edges(builder, road_y, h)
    keep_clear = (
        roads + paths + [b.grown(2.0) for b in buildings] + [Rect(RAMP_X0 - 2, -HALF, PLATEAU_X + 2, HALF)]
    )
    _scatter(builder, rng, trees, signs, keep_clear, roads + paths, ground_z)
    meta = {
        "classes": ["ground", "trail", "grass", "vegetation", "tree_trunk", "wall", "sign", "ceiling"],
        "region": [-HALF + 1, -HALF + 1, HALF - 1, HALF - 1],
        "roads": [r.as_list() for r in roads],
        "paths": [p.as_list() for p in paths],
        "buildings": [b.as_list() for b in buildings],
        "ramp": [RAMP_X0, road_y - ROAD_HALF, PLATEAU_X, road_y + ROAD_HALF],
        "plateau": [PLATEAU_X, -HALF, HALF, HALF, h],
    }
    return builder.build("campus", (-HALF + 6.0, road_y, 0.0), seed, meta)


def _blocks(road_x: float, road_y: float) -> list[Rect]:
    """Lawn blocks between the roads, the plateau edge and the hedge."""
    margin = ROAD_HALF + 1.0
    xs = [(-HALF + 2, road_x - margin), (road_x + margin, RAMP_X0 - 2), (PLATEAU_X + 2, HALF - 2)]
    ys = [(-HALF + 2, road_y - margin - 0.5), (road_y + margin + 0.5, HALF - 2)]
    return [Rect(x0, y0, x1, y1) for x0, x1 in xs for y0, y1 in ys]


def _snap(v: float) -> float:
    return float(np.round(v * 2) / 2)


def _place_building(block: Rect, road_y: float, rng) -> tuple[Rect, Rect | None]:
    width = _snap(rng.uniform(12, max(12.5, min(24, block.w - 8))))
    depth = _snap(rng.uniform(10, max(10.5, min(18, block.h - 10))))
    width, depth = min(width, block.w - 4), min(depth, block.h - 6)
    x0 = _snap(rng.uniform(block.x0 + 2, block.x1 - 2 - width))
    north = block.cy > road_y
    # leave room for the path between the building and the road
    y0 = (
        _snap(block.y0 + rng.uniform(4, max(4.5, block.h - depth - 2)))
        if north
        else _snap(block.y1 - rng.uniform(4, max(4.5, block.h - depth - 2)) - depth)
    )
    footprint = Rect(x0, y0, x0 + width, y0 + depth)
    door_x = _snap(footprint.cx)
    if north:
        path = Rect(door_x - 1.25, road_y + ROAD_HALF, door_x + 1.25, footprint.y0)
    else:
        path = Rect(door_x - 1.25, footprint.y1, door_x + 1.25, road_y - ROAD_HALF)
    return footprint, path


def _lawn_path(block: Rect, footprint: Rect, road_y: float, rng) -> Rect | None:
    """A straight footpath across the lawn beside the building, from the road to the block's far edge."""
    left, right = footprint.x0 - block.x0, block.x1 - footprint.x1
    if max(left, right) < 5:
        return None
    x = _snap(block.x0 + left / 2) if left > right else _snap(footprint.x1 + right / 2)
    north = block.cy > road_y
    y0, y1 = (road_y + ROAD_HALF, block.y1) if north else (block.y0, road_y - ROAD_HALF)
    return Rect(x - 1.25, y0, x + 1.25, y1)


def _add_ground(builder: MeshBuilder, road_y: float, h: float, roads, paths, buildings, ground_z) -> None:
    edges = [r.x0 for r in roads + paths + buildings] + [r.x1 for r in roads + paths + buildings]
    xs = np.unique(np.concatenate([np.arange(-HALF, HALF + 1e-9, 2.0), edges, [RAMP_X0, PLATEAU_X]]))
    ys = np.unique(
        np.concatenate(
            [
                np.arange(-HALF, HALF + 1e-9, 2.0),
                [r.y0 for r in roads + paths + buildings],
                [r.y1 for r in roads + paths + buildings],
            ]
        )
    )

    def classify(cx, cy):
        ids = np.full(cx.shape, CLASS_ID["grass"], np.uint8)
        ids[in_any(cx, cy, paths)] = CLASS_ID["trail"]
        ids[in_any(cx, cy, roads + buildings)] = CLASS_ID["ground"]
        return ids

    ramp = Rect(RAMP_X0, road_y - ROAD_HALF, PLATEAU_X, road_y + ROAD_HALF)
    lower = xs[xs <= PLATEAU_X]
    builder.grid(
        lower, ys, lambda x, y: np.zeros_like(x), classify, keep=lambda cx, cy: ~ramp.contains(cx, cy)
    )
    ramp_ys = ys[(ys >= ramp.y0) & (ys <= ramp.y1)]
    ramp_xs = lower[lower >= RAMP_X0]
    builder.grid(ramp_xs, ramp_ys, ground_z, classify)
    builder.grid(xs[xs >= PLATEAU_X], ys, lambda x, y: np.full_like(x, h), classify)


def _add_edges(builder: MeshBuilder, road_y: float, h: float) -> None:
    """Parapet along the plateau edge and both ramp sides, and the hedge around the campus."""
    top = h + 0.9
    y_lo, y_hi = road_y - ROAD_HALF, road_y + ROAD_HALF
    builder.box(PLATEAU_X - PARAPET, -HALF, PLATEAU_X, y_lo - PARAPET, -0.05, top, "wall")
    builder.box(PLATEAU_X - PARAPET, y_hi + PARAPET, PLATEAU_X, HALF, -0.05, top, "wall")
    builder.box(RAMP_X0, y_lo - PARAPET, PLATEAU_X, y_lo, -0.05, top, "wall")
    builder.box(RAMP_X0, y_hi, PLATEAU_X, y_hi + PARAPET, -0.05, top, "wall")
    for x_lo, x_hi, z in ((-HALF, PLATEAU_X, 0.0), (PLATEAU_X, HALF, h)):
        builder.box(x_lo, -HALF, x_hi, -HALF + 1.0, z - 0.05, z + 1.3, "vegetation")
        builder.box(x_lo, HALF - 1.0, x_hi, HALF, z - 0.05, z + 1.3, "vegetation")
    builder.box(-HALF, -HALF + 1.0, -HALF + 1.0, HALF - 1.0, -0.05, 1.3, "vegetation")
    builder.box(HALF - 1.0, -HALF + 1.0, HALF, HALF - 1.0, h - 0.05, h + 1.3, "vegetation")
    builder.box(HALF, -HALF, HALF + 0.01, HALF, -0.05, h, "wall")  # plateau's outer face


def _scatter(builder: MeshBuilder, rng, trees: int, signs: int, keep_clear, walkways, ground_z) -> None:
    placed: list[tuple[float, float]] = []
    for _ in range(trees * 30):
        if len(placed) >= trees:
            break
        x, y = rng.uniform(-HALF + 3, HALF - 3, 2)
        if in_any(x, y, keep_clear) or any((x - px) ** 2 + (y - py) ** 2 < 36 for px, py in placed):
            continue
        placed.append((x, y))
        builder.tree(x, y, float(ground_z(x, y)), rng)
    count = 0
    for _ in range(signs * 30):
        if count >= signs:
            break
        walk = walkways[int(rng.integers(len(walkways)))]
        x, y, yaw = walk.roadside_point(rng, offset=1.0)
        if (
            in_any(x, y, keep_clear)
            or max(abs(x), abs(y)) > HALF - 3
            or any((x - px) ** 2 + (y - py) ** 2 < 4 for px, py in placed)
        ):
            continue
        add_sign(builder, x, y, float(ground_z(x, y)), yaw)
        count += 1
