"""The class colours as a lookup table, for the camera renderer and the world viewer."""

from __future__ import annotations

import numpy as np

from schemas.classes import CLASSES, PALETTE


def palette_array() -> np.ndarray:
    """(len(CLASSES), 3) uint8 lookup table indexed by class id."""
    return np.array([PALETTE[name] for name in CLASSES], dtype=np.uint8)
