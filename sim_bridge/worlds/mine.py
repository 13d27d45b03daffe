"""An underground room-and-pillar mine: square pillars separated by entries (spans), a flat ceiling,
a rough floor (class tunnel_floor), mud patches that are the floor geometry with another label,
scattered rock rubble, and boundary walls (ribs).

With the defaults: 5 x 5 pillars of 9 x 9 m, 12 m entries, so 117 x 117 m centred on the origin.
"""

from __future__ import annotations

import numpy as np

from schemas.classes import CLASS_ID
from sim_bridge.world import World
from sim_bridge.worlds.builder import MeshBuilder


def make_mine(
    seed: int = 0,
    pillars: int = 5,
    pillar: float = 9.0,
    span: float = 12.0,
    ceiling: float = 3.5,
    roughness: float = 0.04,
    mud_patches: int = 7,
    rubble: int = 12,
) -> World:
    rng = np.random.default_rng(seed)
    half = (pillars * pillar + (pillars + 1) * span) / 2
    starts = -half + span + np.arange(pillars) * (pillar + span)
    pillar_rects = [(x, y, x + pillar, y + pillar) for x in starts for y in starts]
    entry_centres = -half + span / 2 + np.arange(pillars + 1) * (pillar + span)
    spawn = (float(entry_centres[pillars // 2]), float(entry_centres[pillars // 2]), 0.0)

    def in_pillar(x, y):
        inside = np.zeros(np.shape(x), bool)
        for x0, y0, x1, y1 in pillar_rects:
            inside |= (x > x0) & (x < x1) & (y > y0) & (y < y1)
        return inside

    floor_z = _floor_noise(rng, roughness)
    patches = _mud_patches(rng, mud_patches, entry_centres, half, spawn)

    def classify(cx, cy):
        ids = np.full(cx.shape, CLASS_ID["tunnel_floor"], np.uint8)
        for px, py, rx, ry in patches:
            ids[((cx - px) / rx) ** 2 + ((cy - py) / ry) ** 2 < 1.0] = CLASS_ID["mud"]
        return ids

    builder = MeshBuilder()
    lines = np.arange(-half, half + 1e-9, 1.0)  # pillar edges fall on these lines (all multiples of 0.5 m)
    lines = np.unique(np.concatenate([lines, starts, starts + pillar]))
    builder.grid(lines, lines, floor_z, classify, keep=lambda cx, cy: ~in_pillar(cx, cy))
    coarse = np.unique(np.concatenate([[-half, half], starts, starts + pillar]))
    ceiling_ids = lambda cx, cy: np.full(cx.shape, CLASS_ID["ceiling"], np.uint8)  # noqa: E731
    builder.grid(
        coarse,
        coarse,
        lambda x, y: np.full_like(x, ceiling),
        ceiling_ids,
        keep=lambda cx, cy: ~in_pillar(cx, cy),
        down=True,
    )
    for x0, y0, x1, y1 in pillar_rects:
        builder.box(x0, y0, x1, y1, -0.3, ceiling, "wall")
    rib = 1.0
    builder.box(-half - rib, -half - rib, half + rib, -half, -0.3, ceiling, "wall")
    builder.box(-half - rib, half, half + rib, half + rib, -0.3, ceiling, "wall")
    builder.box(-half - rib, -half, -half, half, -0.3, ceiling, "wall")
    builder.box(half, -half, half + rib, half, -0.3, ceiling, "wall")
    rocks = _add_rubble(builder, rng, rubble, entry_centres, half, spawn, floor_z)
    meta = {
        "classes": ["tunnel_floor", "mud", "wall", "ceiling", "rock"],
        "region": [-half, -half, half, half],
        "pillars": [list(map(float, r)) for r in pillar_rects],
        "ceiling": ceiling,
        "mud_patches": [list(map(float, p)) for p in patches],
        "rocks": rocks,
    }
    return builder.build("mine", spawn, seed, meta)


def _floor_noise(rng: np.random.Generator, amplitude: float):
    """Smooth bumps (a few sines) plus grain, bounded by ``amplitude`` in total."""
    k = rng.uniform(0.2, 0.8, size=(4, 2)) * rng.choice([-1, 1], size=(4, 2))
    phase = rng.uniform(0, 2 * np.pi, size=4)

    def z(x, y):
        waves = sum(np.sin(k[i, 0] * x + k[i, 1] * y + phase[i]) for i in range(4)) / 4
        grain = np.sin(7.3 * x + 3.1) * np.sin(6.7 * y + 1.3)
        return amplitude * (0.75 * waves + 0.25 * grain)

    return z


def _entry_point(rng: np.random.Generator, entry_centres: np.ndarray, half: float) -> tuple[float, float]:
    """A random point along an entry (between pillar rows or columns)."""
    along = rng.uniform(-half + 2, half - 2)
    across = float(rng.choice(entry_centres)) + rng.uniform(-3, 3)
    return (along, across) if rng.random() < 0.5 else (across, along)


def _mud_patches(rng, count, entry_centres, half, spawn):
    patches = []
    while len(patches) < count:
        x, y = _entry_point(rng, entry_centres, half)
        if np.hypot(x - spawn[0], y - spawn[1]) < 8:
            continue
        patches.append((x, y, rng.uniform(2.0, 5.0), rng.uniform(2.0, 4.5)))
    return patches


def _add_rubble(builder, rng, count, entry_centres, half, spawn, floor_z) -> list[list[float]]:
    rocks = []
    while len(rocks) < count:
        x, y = _entry_point(rng, entry_centres, half)
        if np.hypot(x - spawn[0], y - spawn[1]) < 6:
            continue
        radii = (rng.uniform(0.5, 1.2), rng.uniform(0.5, 1.2), rng.uniform(0.4, 0.8))
        z = float(floor_z(np.array(x), np.array(y)))
        builder.blob((x, y, z), radii, "rock", rng, roughness=0.2)
        rocks.append([float(x), float(y), float(radii[2])])
    return rocks
