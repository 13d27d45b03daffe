"""Segmentation without transport: frame checks, the oracle, and labels from a segmenter's result."""

from __future__ import annotations

import numpy as np

from schemas import CameraInfo, Header, LabelImage

MIN_SIDE = 16  # pixels; the network downsamples by 32, and a smaller image is no camera's


class FrameError(ValueError):
    def __init__(self, reason: str, message: str):
        super().__init__(message)
        self.reason = reason


def check_frame(rgb: np.ndarray, camera: CameraInfo | None, blank_level: float, blank_contrast: float) -> None:
    """Raise ``FrameError`` for a frame the network should not see: empty, tiny, not the camera's size,
    or blank (all black or saturated, nearly without contrast)."""
    height, width = rgb.shape[:2]
    if rgb.size == 0:
        raise FrameError("empty", f"empty {width}x{height} image")
    if min(height, width) < MIN_SIDE:
        raise FrameError("too_small", f"{width}x{height} image, smaller than {MIN_SIDE} pixels a side")
    if camera is not None and (width, height) != (camera.width, camera.height):
        raise FrameError("size_mismatch", f"{width}x{height} image, camera info says {camera.width}x{camera.height}")
    sample = rgb[::4, ::4].astype(np.float32)
    level, contrast = float(sample.mean()), float(sample.std())
    if contrast < blank_contrast and (level < blank_level or level > 255.0 - blank_level):
        raise FrameError("blank", f"blank frame (mean level {level:.1f}, contrast {contrast:.2f})")


def oracle_labels(gt: LabelImage) -> LabelImage:
    """The simulator's ground-truth labels, restamped as the segmentation output."""
    return LabelImage(header=Header(stamp=gt.stamp, frame_id=gt.header.frame_id, seq=gt.header.seq),
                      data=gt.data, classes=gt.classes)


def model_labels(header: Header, labels: np.ndarray, classes: list[str], confidence: np.ndarray | None) -> LabelImage:
    """The network's labels with the RGB frame's stamp and sequence number."""
    return LabelImage(header=Header(stamp=header.stamp, frame_id=header.frame_id, seq=header.seq), data=labels,
                      classes=classes, confidence=confidence)
