import numpy as np
import pytest

from services.segmentation.config import DEFAULT_WEIGHTS


@pytest.fixture(scope="session")
def frames():
    """Simulator camera frames (RGB, depth, labels, camera info) of two worlds, seeds nobody trained on."""
    from sim_bridge.dataset import render_frames
    from sim_bridge.worlds import make_world

    return render_frames(make_world("campus", seed=3), 3, seed=1) + render_frames(make_world("mine", seed=3), 3, seed=1)


@pytest.fixture(scope="session")
def segmenter():
    from schemas.classes import CLASSES
    from services.segmentation.inference import load_segmenter

    return load_segmenter(DEFAULT_WEIGHTS, CLASSES, "cpu", "auto", threads=1)


def pixel_accuracy(pred: np.ndarray, truth: np.ndarray) -> float:
    return float((pred == truth).mean())
