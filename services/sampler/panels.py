"""The three panels of the paper's Fig. 3, side by side: labels, normalised utility, sampled pixels."""

from __future__ import annotations

import zlib

import cv2
import numpy as np

CLASS_COLOURS: dict[str, tuple[int, int, int]] = {
    "none": (0, 0, 0),
    "ground": (128, 64, 128),
    "trail": (210, 170, 100),
    "tunnel_floor": (110, 100, 90),
    "grass": (60, 170, 60),
    "vegetation": (20, 110, 30),
    "mud": (90, 60, 30),
    "rock": (140, 140, 140),
    "wall": (70, 70, 160),
    "door": (200, 120, 40),
    "tree_trunk": (100, 50, 20),
    "sign": (255, 230, 0),
    "ceiling": (60, 60, 60),
}
SAMPLE_COLOUR = (0, 255, 0)  # the paper's green dots


def class_colour(name: str) -> tuple[int, int, int]:
    """Fixed colours for the simulator's classes; any other name gets a stable colour from its hash."""
    if name in CLASS_COLOURS:
        return CLASS_COLOURS[name]
    h = zlib.crc32(name.encode())
    return (h & 0xFF, (h >> 8) & 0xFF, (h >> 16) & 0xFF)


def colour_labels(labels: np.ndarray, classes: list[str]) -> np.ndarray:
    lut = np.zeros((256, 3), np.uint8)
    for i, name in enumerate(classes[:256]):
        lut[i] = class_colour(name)
    lut[len(classes) :] = (255, 0, 255)  # ids beyond the name table stand out
    return lut[labels]


def utility_heat(U: np.ndarray) -> np.ndarray:
    """U / max U through the inferno colour map (RGB); all black when U is zero everywhere."""
    peak = float(U.max()) if U.size else 0.0
    scaled = np.zeros(U.shape, np.uint8) if peak <= 0 else np.clip(U * (255.0 / peak), 0, 255).astype(np.uint8)
    return cv2.cvtColor(cv2.applyColorMap(scaled, cv2.COLORMAP_INFERNO), cv2.COLOR_BGR2RGB)


def sampled_pixels(labels_rgb: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    out = (labels_rgb * 0.6).astype(np.uint8)  # dimmed, so the dots read
    radius = max(2, labels_rgb.shape[1] // 120)
    for u, v in np.asarray(pixels).reshape(-1, 2).tolist():
        cv2.circle(out, (int(u), int(v)), radius, SAMPLE_COLOUR, -1, lineType=cv2.LINE_AA)
    return out


def figure3(labels: np.ndarray, classes: list[str], U: np.ndarray, pixels: np.ndarray) -> np.ndarray:
    """H x 3W x 3 uint8 RGB: (a) labels, (b) normalised utility, (c) sampled pixels."""
    coloured = colour_labels(labels, classes)
    return np.ascontiguousarray(np.hstack([coloured, utility_heat(U), sampled_pixels(coloured, pixels)]))
