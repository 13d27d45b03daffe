"""The exploration boundary: a box, an xy polygon, both or neither (unbounded)."""

from __future__ import annotations

import numpy as np
from matplotlib.path import Path

from services.validator.config import BoundarySettings


class Boundary:
    def __init__(self, settings: BoundarySettings):
        self.box = None if settings.box is None else np.asarray(settings.box, dtype=np.float64).reshape(2, 3)
        self.polygon = None if settings.polygon is None else Path(np.asarray(settings.polygon, dtype=np.float64))

    def inside(self, points: np.ndarray) -> np.ndarray:
        ok = np.ones(len(points), dtype=bool)
        if self.box is not None:
            ok &= np.all((points >= self.box[0]) & (points <= self.box[1]), axis=1)
        if self.polygon is not None and len(points):
            ok &= self.polygon.contains_points(points[:, :2])
        return ok
