"""Ours against the plain reference on random label images, and the distance metric they share."""

import numpy as np
import pytest

from schemas.classes import CLASSES
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler, depth_range, probability
from services.sampler.utility import distance_to

from . import reference
from .conftest import camera_for


def random_frame(rng: np.random.Generator, shape=(37, 53)):
    """Blobby labels (so that classes form regions, as in real frames) with a few unknown ids."""
    coarse = rng.integers(0, len(CLASSES) + 2, (shape[0] // 6 + 1, shape[1] // 6 + 1))
    labels = np.kron(coarse, np.ones((6, 6), int))[: shape[0], : shape[1]]
    noise = rng.random(shape) < 0.05
    labels[noise] = rng.integers(0, len(CLASSES), noise.sum())
    depth = rng.uniform(0.2, 25.0, shape).astype(np.float32)  # some beyond the camera's 20 m
    holes = rng.random(shape) < 0.05
    depth[holes] = rng.choice([0.0, np.nan], holes.sum())
    return labels.astype(np.uint8), depth


CONFIGS = {
    "paper defaults": {},
    "per-class weights": {"roles": {**SamplerConfig().roles, "trail": {"role": "traversable", "c_a": 1.5, "interest": True},
                                    "rock": {"role": "obstacle", "c_b": 9.0}, "grass": {"role": "baseline", "value": 2.0}}},
    "interest everywhere": {"c_c": 0.05, "roles": {**SamplerConfig().roles, "ground": {"role": "traversable", "interest": True}}},
    "uniform": {"mode": "uniform"},
    "steps 1 and sqrt(2)": {"distance_metric": "quasi_euclidean", "c_c": 0.05,
                            "roles": {**SamplerConfig().roles, "trail": {"role": "traversable", "interest": True}}},
}


@pytest.mark.parametrize("name", CONFIGS)
@pytest.mark.parametrize("seed", range(4))
def test_ours_equals_the_reference_on_random_frames(name, seed):
    rng = np.random.default_rng(seed)
    labels, depth = random_frame(rng)
    config = SamplerConfig(**CONFIGS[name])
    camera = camera_for(labels)
    ours = Sampler(config).utility_map(labels, depth, list(CLASSES), camera)
    plain = reference.uniform if config.mode == "uniform" else reference.utility
    ref = plain(labels, depth, list(CLASSES), config, depth_range(config, camera))
    assert ref.max() > 0
    # float32 arithmetic on values up to ~200, and distances within 1e-5 relative (below).
    np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(probability(ours), reference.probability(ref), rtol=1e-4, atol=1e-9)


def patchwork_frame(rng: np.random.Generator, shape=(41, 57)):
    """Rectangles of random classes on an empty background: the traversable pixels fill only part of
    the image (sometimes touching its border), obstacles and signs lie inside or outside that part,
    and a band without depth cuts through it."""
    labels = np.zeros(shape, np.uint8)
    for _ in range(int(rng.integers(2, 9))):
        y, x = rng.integers(0, shape[0]), rng.integers(0, shape[1])
        h, w = rng.integers(1, shape[0] // 2), rng.integers(1, shape[1] // 2)
        labels[y : y + h, x : x + w] = rng.integers(1, len(CLASSES))
    depth = rng.uniform(0.5, 15.0, shape).astype(np.float32)
    # No depth in a band: traversable pixels there still count as neighbours of those with depth.
    band = int(rng.integers(0, shape[0] - 5))
    depth[band : band + 5] = np.nan
    return labels, depth


@pytest.mark.parametrize("seed", range(12))
def test_ours_equals_the_reference_when_traversable_pixels_fill_only_part_of_the_image(seed):
    labels, depth = patchwork_frame(np.random.default_rng(100 + seed))
    config = SamplerConfig(**CONFIGS["per-class weights"])
    camera = camera_for(labels)
    ours = Sampler(config).utility_map(labels, depth, list(CLASSES), camera)
    ref = reference.utility(labels, depth, list(CLASSES), config, depth_range(config, camera))
    np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize("metric", reference.STEPS)
def test_fixed_point_chamfer_equals_dijkstra_on_the_same_step_costs(metric):
    rng = np.random.default_rng(5)
    for density in (0.0005, 0.01, 0.3):
        target = rng.random((90, 120)) < density
        # 20 fraction bits: the steps are within 5e-7 of their values.
        ref = reference.distance_to(target, reference.STEPS[metric])
        np.testing.assert_allclose(distance_to(target, metric), ref, rtol=1e-6, atol=1e-6)
    assert np.isinf(reference.distance_to(np.zeros((3, 3), bool), reference.STEPS[metric])).all()
    assert np.isinf(distance_to(np.zeros((3, 3), bool), metric)).all()
