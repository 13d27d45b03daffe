"""A world: a triangle mesh (z up, metres) with one semantic class per face, ray-cast with Embree."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh

from schemas.classes import CLASSES


@dataclass
class World:
    name: str
    mesh: trimesh.Trimesh
    face_class: np.ndarray  # (F,) uint8 ids into schemas.classes.CLASSES
    spawn: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y, yaw; z follows the terrain
    seed: int = 0
    meta: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.face_class = np.asarray(self.face_class, dtype=np.uint8)
        if len(self.face_class) != len(self.mesh.faces):
            raise ValueError(f"{self.name}: {len(self.face_class)} face labels for {len(self.mesh.faces)} faces")
        self._intersector = trimesh.ray.ray_pyembree.RayMeshIntersector(self.mesh)

    def raycast(self, origins: np.ndarray, directions: np.ndarray, max_range: float = np.inf):
        """First hit of each ray: (range, class id, face index); misses are (inf, 0, -1)."""
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        n = len(directions)
        if len(origins) == 1 and n > 1:
            origins = np.broadcast_to(origins, (n, 3))
        ranges = np.full(n, np.inf)
        classes = np.zeros(n, dtype=np.uint8)
        faces = np.full(n, -1, dtype=np.int64)
        if n == 0:
            return ranges, classes, faces
        locations, ray_idx, tri_idx = self._intersector.intersects_location(origins, directions, multiple_hits=False)
        if len(ray_idx):
            r = np.einsum("ij,ij->i", locations - origins[ray_idx], directions[ray_idx])
            ranges[ray_idx] = r
            faces[ray_idx] = tri_idx
            classes[ray_idx] = self.face_class[tri_idx]
        miss = ranges > max_range
        ranges[miss], classes[miss], faces[miss] = np.inf, 0, -1
        return ranges, classes, faces

    def surface_below(self, xy: np.ndarray, z_from: float | np.ndarray):
        """Height and class of the first surface straight below each (x, y) from ``z_from``."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        z0 = np.broadcast_to(np.asarray(z_from, dtype=np.float64), (len(xy),))
        origins = np.column_stack([xy, z0])
        ranges, classes, _ = self.raycast(origins, np.tile([0.0, 0.0, -1.0], (len(xy), 1)))
        return z0 - ranges, classes

    @property
    def bounds(self) -> np.ndarray:
        return self.mesh.bounds

    def class_areas(self) -> dict[str, float]:
        areas = np.bincount(self.face_class, weights=self.mesh.area_faces, minlength=len(CLASSES))
        return {CLASSES[i]: float(a) for i, a in enumerate(areas) if a > 0}
