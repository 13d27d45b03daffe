"""Campus pieces: axis-aligned rectangles, buildings with doorways and an interior wall, signs."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sim_bridge.worlds.builder import MeshBuilder

WALL_T = 0.3
STOREY = 3.5
LINTEL = 2.5


@dataclass(frozen=True)
class Rect:
    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def w(self) -> float:
        return self.x1 - self.x0

    @property
    def h(self) -> float:
        return self.y1 - self.y0

    @property
    def cx(self) -> float:
        return (self.x0 + self.x1) / 2

    @property
    def cy(self) -> float:
        return (self.y0 + self.y1) / 2

    def contains(self, x, y):
        return (x > self.x0) & (x < self.x1) & (y > self.y0) & (y < self.y1)

    def grown(self, d: float) -> Rect:
        return Rect(self.x0 - d, self.y0 - d, self.x1 + d, self.y1 + d)

    def as_list(self) -> list[float]:
        return [float(v) for v in (self.x0, self.y0, self.x1, self.y1)]

    def roadside_point(self, rng: np.random.Generator, offset: float) -> tuple[float, float, float]:
        """A point ``offset`` beyond a long edge, and the yaw that faces back onto the rectangle."""
        side = rng.choice([-1.0, 1.0])
        if self.w >= self.h:
            x = rng.uniform(self.x0 + 1, self.x1 - 1)
            y = (self.y1 + offset) if side > 0 else (self.y0 - offset)
            return x, y, -side * np.pi / 2
        y = rng.uniform(self.y0 + 1, self.y1 - 1)
        x = (self.x1 + offset) if side > 0 else (self.x0 - offset)
        return x, y, (np.pi if side > 0 else 0.0)


def in_any(x, y, rects) -> np.ndarray:
    x, y = np.asarray(x, float), np.asarray(y, float)
    inside = np.zeros(np.broadcast(x, y).shape, bool)
    for r in rects:
        inside |= r.contains(x, y)
    return inside


def add_building(builder: MeshBuilder, fp: Rect, z: float, door_side: str, rng: np.random.Generator) -> None:
    """Outer walls inside the footprint, a 2 m doorway on ``door_side`` ("N"/"S") at the centre, a
    1.5 m back door, an interior wall with a 1.5 m doorway across the long side, a roof (ceiling)."""
    t, z0, z1 = WALL_T, z - 0.05, z + STOREY + 0.25  # walls poke through the roof for a top-down view
    door_x = float(np.round(fp.cx * 2) / 2)
    front = [(door_x - 1.0 - fp.x0, door_x + 1.0 - fp.x0)]
    back_at = float(rng.uniform(1.5, fp.w - 3.0))
    back = [(back_at, back_at + 1.5)]
    south, north = (front, back) if door_side == "S" else (back, front)
    builder.wall_with_openings((fp.x0, fp.y0 + t / 2), (fp.x1, fp.y0 + t / 2), t, z0, z1, south, z + LINTEL)
    builder.wall_with_openings((fp.x0, fp.y1 - t / 2), (fp.x1, fp.y1 - t / 2), t, z0, z1, north, z + LINTEL)
    builder.wall((fp.x0 + t / 2, fp.y0 + t), (fp.x0 + t / 2, fp.y1 - t), t, z0, z1)
    builder.wall((fp.x1 - t / 2, fp.y0 + t), (fp.x1 - t / 2, fp.y1 - t), t, z0, z1)
    # interior wall across the building, keeping clear of the front doorway
    choices = [x for x in np.arange(fp.x0 + 3.0, fp.x1 - 3.0, 0.5) if abs(x - door_x) > 2.0]
    if choices:
        x = float(rng.choice(choices))
        span = fp.h - 2 * t
        gap = float(rng.uniform(0.5, span - 2.0))
        builder.wall_with_openings(
            (x, fp.y0 + t), (x, fp.y1 - t), 0.15, z0, z1, [(gap, gap + 1.5)], z + LINTEL
        )
    builder.box(fp.x0, fp.y0, fp.x1, fp.y1, z + STOREY, z + STOREY + 0.2, "ceiling", bottom=True)


def add_sign(builder: MeshBuilder, x: float, y: float, z: float, yaw: float) -> None:
    """A 0.9 x 0.6 m board on a post, 1.0-1.7 m up, its face looking along ``yaw``."""
    along = np.array([-np.sin(yaw), np.cos(yaw)])
    centre = np.array([x, y])
    builder.wall(centre - along * 0.05, centre + along * 0.05, 0.1, z - 0.05, z + 1.0, "sign")
    builder.wall(centre - along * 0.45, centre + along * 0.45, 0.06, z + 1.0, z + 1.7, "sign")
