"""A world: a triangle mesh (z up, metres) with one semantic class per face, ray-cast with Embree."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import trimesh

from schemas.classes import CLASSES
from sim_bridge import embree


@dataclass(frozen=True)
class Planes:
    face_group: np.ndarray  # (F,) int32 group of each face
    normal: tuple[np.ndarray, np.ndarray, np.ndarray]  # per group, one float32 array per axis
    offset: np.ndarray  # (G,) float32: normal · x = offset, x relative to World._offset
    cls: np.ndarray  # (G,) uint8
    valid: np.ndarray  # (G,) bool: a real plane (not a degenerate face)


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

    @cached_property
    def _offset(self) -> np.ndarray:
        """Embree works in float32: casting relative to the mesh centre keeps ~1e-5 m precision."""
        return self.mesh.bounds.mean(axis=0) if len(self.mesh.vertices) else np.zeros(3)

    @cached_property
    def scene(self) -> embree.Scene:
        """The Embree scene, for kernels that cast their own rays."""
        vertices = (np.asarray(self.mesh.vertices, dtype=np.float64) - self._offset).astype(np.float32)
        return embree.Scene(vertices, self.mesh.faces)

    @cached_property
    def face_normals(self) -> np.ndarray:
        """(F, 3) float32 unit normals, for shading."""
        return np.asarray(self.mesh.face_normals, dtype=np.float32)

    @cached_property
    def planes(self) -> Planes:
        """Faces grouped by plane and class (a flat floor of many triangles is one group)."""
        normals = np.asarray(self.mesh.face_normals, dtype=np.float64)
        first_vertex = np.asarray(self.mesh.vertices, dtype=np.float64)[self.mesh.faces[:, 0]] - self._offset
        offsets = np.einsum("ij,ij->i", normals, first_vertex)
        key = np.column_stack([np.round(normals * 1e4), np.round(offsets * 1e3), self.face_class])
        _, first, face_group = np.unique(key, axis=0, return_index=True, return_inverse=True)
        n = normals[first].astype(np.float32)
        valid = np.linalg.norm(n, axis=1) > 0.5  # degenerate faces have no normal
        return Planes(face_group.reshape(-1).astype(np.int32), tuple(np.ascontiguousarray(n[:, k]) for k in range(3)),
                      offsets[first].astype(np.float32), self.face_class[first], valid)

    def cast(self, origins: np.ndarray, unit_dirs: np.ndarray, max_range: float | np.ndarray = np.inf):
        """Fast path: (range float32, face int32) of unit rays from one origin or one each; misses are (inf, -1)."""
        n = len(unit_dirs)
        ranges, faces = np.full(n, np.inf, np.float32), np.full(n, -1, np.int32)
        if n == 0 or len(self.mesh.faces) == 0:
            return ranges, faces
        local = np.ascontiguousarray((np.asarray(origins, float) - self._offset).reshape(-1, 3), dtype=np.float32)
        dirs = np.ascontiguousarray(unit_dirs, dtype=np.float32)
        limit = np.minimum(np.asarray(max_range, np.float32).reshape(-1), embree.FAR)
        embree.cast_into(self.scene.handle, local, dirs, limit, np.arange(n), ranges, faces)
        return ranges, faces

    def raycast(self, origins: np.ndarray, directions: np.ndarray, max_range: float = np.inf):
        """First hit of each ray: (range, class id, face index); misses are (inf, 0, -1)."""
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        directions = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        n = len(directions)
        if len(origins) == 1 and n > 1:
            origins = np.broadcast_to(origins, (n, 3))
        norms = np.linalg.norm(directions, axis=1, keepdims=True)
        unit = np.divide(directions, norms, out=np.zeros_like(directions), where=norms > 0)
        ranges32, faces32 = self.cast(origins, unit, max_range)
        faces = faces32.astype(np.int64)
        ranges = ranges32.astype(np.float64)
        classes = np.where(faces >= 0, self.face_class[np.maximum(faces, 0)], 0).astype(np.uint8)
        return ranges, classes, faces

    def surface_below(self, xy: np.ndarray, z_from: float | np.ndarray):
        """Height and class of the first surface straight below each (x, y) from ``z_from``."""
        xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        z0 = np.broadcast_to(np.asarray(z_from, dtype=np.float64), (len(xy),))
        origins = np.column_stack([xy, z0])
        ranges, faces = self.cast(origins, np.broadcast_to(np.float32([0.0, 0.0, -1.0]), (len(xy), 3)))
        classes = np.where(faces >= 0, self.face_class[np.maximum(faces, 0)], 0).astype(np.uint8)
        return z0 - ranges.astype(np.float64), classes

    @property
    def bounds(self) -> np.ndarray:
        return self.mesh.bounds

    def class_areas(self) -> dict[str, float]:
        areas = np.bincount(self.face_class, weights=self.mesh.area_faces, minlength=len(CLASSES))
        return {CLASSES[i]: float(a) for i, a in enumerate(areas) if a > 0}
