"""The trained network on simulator frames: accurate, any image size, ONNX Runtime agreeing with PyTorch."""

import numpy as np
import pytest

from schemas.classes import CLASSES
from services.segmentation import weights
from services.segmentation.config import DEFAULT_WEIGHTS
from services.segmentation.inference import (
    Eager,
    OnnxRuntime,
    agreement,
    load_segmenter,
    pick_device,
    probe_frame,
)
from tests.segmentation.conftest import pixel_accuracy


def test_the_model_labels_frames_of_unseen_seeds(segmenter, frames):
    for rgb, _, truth, _ in frames:
        result = segmenter(rgb.data)
        assert result.labels.shape == truth.data.shape and result.labels.dtype == np.uint8
        assert pixel_accuracy(result.labels, truth.data) > 0.9
        assert result.confidence.shape == truth.data.shape
        assert 0 < result.confidence.min() and result.confidence.max() <= 1 + 1e-6


@pytest.mark.parametrize("size", [(240, 320), (250, 333), (97, 131)])
def test_onnx_runtime_agrees_with_the_eager_pass_at_any_size(size, frames):
    import cv2

    net, _ = weights.load(DEFAULT_WEIGHTS, CLASSES)
    eager, onnx = Eager(net, pick_device("cpu")), OnnxRuntime(net, 1, probe_frame())
    for rgb, *_ in frames[::2]:
        image = cv2.resize(rgb.data, size[::-1], interpolation=cv2.INTER_AREA)
        a, b = eager(image), onnx(image)
        assert a.labels.shape == size
        assert agreement(a, b) >= 0.99
        np.testing.assert_allclose(a.confidence, b.confidence, atol=1e-3)


def test_backend_choice_and_device_errors():
    assert load_segmenter(DEFAULT_WEIGHTS, CLASSES, "cpu", "eager").name == "eager"
    assert load_segmenter(DEFAULT_WEIGHTS, CLASSES, "cpu", "onnx").name == "onnx"
    if not __import__("torch").cuda.is_available():
        with pytest.raises(ValueError, match="no CUDA device"):
            pick_device("cuda")
    assert pick_device("cpu").type == "cpu"
