"""Mesh pieces for the world generators: heightfield grids, extruded prisms, walls, blobs.

Every piece is appended with one class id per face; ``build`` turns the lot into a World.
Faces wind counter-clockwise seen from outside, so floors face +z and ceilings -z.
"""

from __future__ import annotations

from functools import cache

import numpy as np
import trimesh

from schemas.classes import CLASS_ID
from sim_bridge.world import World


@cache
def _icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    sphere = trimesh.creation.icosphere(subdivisions=subdivisions)
    return np.array(sphere.vertices), np.array(sphere.faces)


class MeshBuilder:
    def __init__(self) -> None:
        self._vertices: list[np.ndarray] = []
        self._faces: list[np.ndarray] = []
        self._classes: list[np.ndarray] = []
        self._count = 0

    def add(self, vertices: np.ndarray, faces: np.ndarray, cls: str | np.ndarray) -> None:
        vertices = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        if isinstance(cls, str):
            labels = np.full(len(faces), CLASS_ID[cls], dtype=np.uint8)
        else:
            labels = np.asarray(cls, dtype=np.uint8).reshape(-1)
        self._vertices.append(vertices)
        self._faces.append(faces + self._count)
        self._classes.append(labels)
        self._count += len(vertices)

    def grid(self, xs, ys, z_of, class_of, keep=None, down: bool = False) -> None:
        """Heightfield over the grid lines xs × ys; class_of/keep take cell-centre arrays.
        ``down`` winds the faces to look down (a ceiling)."""
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        gx, gy = np.meshgrid(xs, ys, indexing="ij")
        vertices = np.column_stack([gx.ravel(), gy.ravel(), np.broadcast_to(z_of(gx, gy), gx.shape).ravel()])
        cx, cy = np.meshgrid((xs[:-1] + xs[1:]) / 2, (ys[:-1] + ys[1:]) / 2, indexing="ij")
        kept = np.ones(cx.shape, bool) if keep is None else np.asarray(keep(cx, cy), bool)
        i, j = np.nonzero(kept)
        ny = len(ys)
        v00, v10, v01, v11 = i * ny + j, (i + 1) * ny + j, i * ny + j + 1, (i + 1) * ny + j + 1
        faces = np.concatenate([np.column_stack([v00, v10, v11]), np.column_stack([v00, v11, v01])])
        labels = np.asarray(class_of(cx, cy), dtype=np.uint8)[i, j]
        if down:
            faces = faces[:, ::-1]
        self.add(vertices, faces, np.concatenate([labels, labels]))

    def prism(
        self, footprint, z0: float, z1: float, cls: str, top: bool = True, bottom: bool = False
    ) -> None:
        """Vertical extrusion of a counter-clockwise polygon (convex for the caps)."""
        ring = np.asarray(footprint, float)
        n = len(ring)
        vertices = np.vstack(
            [np.column_stack([ring, np.full(n, z0)]), np.column_stack([ring, np.full(n, z1)])]
        )
        k = np.arange(n)
        nxt = (k + 1) % n
        faces = [np.column_stack([k, nxt, nxt + n]), np.column_stack([k, nxt + n, k + n])]
        fan = np.arange(1, n - 1)
        if top:
            faces.append(np.column_stack([np.full(n - 2, n), fan + n, fan + 1 + n]))
        if bottom:
            faces.append(np.column_stack([np.zeros(n - 2, int), fan + 1, fan]))
        self.add(vertices, np.concatenate(faces), cls)

    def box(
        self, xmin: float, ymin: float, xmax: float, ymax: float, z0: float, z1: float, cls: str, **kw
    ) -> None:
        self.prism([(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)], z0, z1, cls, **kw)

    def wall(self, p0, p1, thickness: float, z0: float, z1: float, cls: str = "wall") -> None:
        """A slab of the given thickness centred on the segment p0-p1."""
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        along = p1 - p0
        length = np.linalg.norm(along)
        if length < 1e-6:
            return
        normal = np.array([-along[1], along[0]]) / length * thickness / 2
        self.prism([p0 - normal, p1 - normal, p1 + normal, p0 + normal], z0, z1, cls)

    def wall_with_openings(
        self, p0, p1, thickness: float, z0: float, z1: float, openings=(), lintel: float | None = None
    ) -> None:
        """A wall along p0-p1 with gaps at (start, end) distances along it; a lintel above each gap
        from ``lintel`` to z1 when given."""
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        length = float(np.linalg.norm(p1 - p0))
        unit = (p1 - p0) / length
        cuts = [0.0]
        for start, end in sorted(openings):
            cuts += [start, end]
            if lintel is not None and lintel < z1:
                self.wall(p0 + unit * start, p0 + unit * end, thickness, lintel, z1)
        cuts.append(length)
        for a, b in zip(cuts[0::2], cuts[1::2], strict=True):
            if b - a > 1e-6:
                self.wall(p0 + unit * a, p0 + unit * b, thickness, z0, z1)

    def cylinder(
        self, x: float, y: float, radius: float, z0: float, z1: float, cls: str, sides: int = 8
    ) -> None:
        angles = np.arange(sides) * 2 * np.pi / sides
        self.prism(np.column_stack([x + radius * np.cos(angles), y + radius * np.sin(angles)]), z0, z1, cls)

    def tree(
        self,
        x: float,
        y: float,
        z: float,
        rng: np.random.Generator,
        crown_base: float = 2.0,
        size: float = 1.0,
    ) -> None:
        """Trunk (tree_trunk) up into a lumpy crown (vegetation) whose lowest point is above crown_base."""
        roughness = 0.15
        radius = size * rng.uniform(1.2, 2.0)
        tall = size * rng.uniform(1.0, 1.5)
        centre = z + crown_base + tall * (1 + roughness) + 0.05
        self.cylinder(x, y, size * rng.uniform(0.15, 0.25), z - 0.1, centre, "tree_trunk")
        self.blob((x, y, centre), (radius, radius, tall), "vegetation", rng, roughness)

    def blob(
        self, center, radii, cls: str, rng: np.random.Generator, roughness: float = 0.2, subdivisions: int = 1
    ) -> None:
        """A lumpy ellipsoid (rock, bush, tree crown)."""
        unit, faces = _icosphere(subdivisions)
        lumps = 1.0 + roughness * rng.uniform(-1, 1, size=(len(unit), 1))
        self.add(unit * lumps * np.asarray(radii, float) + np.asarray(center, float), faces, cls)

    def build(self, name: str, spawn, seed: int, meta: dict) -> World:
        vertices = np.concatenate(self._vertices)
        faces = np.concatenate(self._faces)
        mesh = trimesh.Trimesh(vertices=vertices, faces=faces, process=False)
        return World(
            name=name,
            mesh=mesh,
            face_class=np.concatenate(self._classes),
            spawn=tuple(map(float, spawn)),
            seed=seed,
            meta=meta,
        )
