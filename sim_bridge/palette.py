"""One RGB colour per semantic class, shared by the camera renderer and the world viewer."""

from __future__ import annotations

import numpy as np

from schemas.classes import CLASSES

PALETTE: dict[str, tuple[int, int, int]] = {
    "none": (135, 180, 230),  # sky
    "ground": (150, 150, 145),
    "trail": (190, 150, 95),
    "tunnel_floor": (110, 95, 80),
    "grass": (90, 160, 60),
    "vegetation": (35, 100, 35),
    "mud": (95, 70, 45),
    "rock": (125, 120, 115),
    "wall": (205, 195, 175),
    "door": (150, 75, 40),
    "tree_trunk": (100, 65, 35),
    "sign": (230, 40, 40),
    "ceiling": (170, 170, 185),
}


def palette_array() -> np.ndarray:
    """(len(CLASSES), 3) uint8 lookup table indexed by class id."""
    return np.array([PALETTE[name] for name in CLASSES], dtype=np.uint8)
