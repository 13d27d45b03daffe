import numpy as np
import pytest

from schemas import CameraInfo
from schemas.classes import CLASS_ID, CLASSES
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler, depth_range

from . import reference


def labels_of(rows: list[str]) -> np.ndarray:
    """A label image from rows of space-separated class names."""
    return np.array([[CLASS_ID[name] for name in row.split()] for row in rows], np.uint8)


def camera_for(labels: np.ndarray, **kw) -> CameraInfo:
    h, w = labels.shape
    values = dict(width=w, height=h, fx=100.0, fy=100.0, cx=(w - 1) / 2, cy=(h - 1) / 2, depth_min=0.1, depth_max=20.0)
    return CameraInfo(**(values | kw))


def both_utilities(labels: np.ndarray, depth, config: SamplerConfig, classes=CLASSES):
    """(ours, reference) U for one frame; depth may be a scalar."""
    depth = np.broadcast_to(np.asarray(depth, np.float32), labels.shape).copy()
    camera = camera_for(labels)
    ours = Sampler(config).utility_map(labels, depth, list(classes), camera)
    ref = reference.utility(labels, depth, list(classes), config, depth_range(config, camera))
    return ours, ref


@pytest.fixture
def check():
    """Assert that ours and the reference both give ``expected`` (float32 tolerance)."""

    def _check(labels, depth, config, expected, classes=CLASSES):
        ours, ref = both_utilities(labels, depth, config, classes)
        np.testing.assert_allclose(ref, expected, rtol=1e-6, atol=1e-6, err_msg="reference")
        np.testing.assert_allclose(ours, expected, rtol=1e-5, atol=1e-5, err_msg="ours")
        return ours

    return _check
