"""Eq. (2) and the sampling: draws follow P, zero-probability pixels are never drawn."""

import itertools

import numpy as np
import pytest
from pydantic import ValidationError
from scipy.stats import chisquare

from services.sampler.config import SamplerConfig
from services.sampler.core import FrameMismatch, Sampler, UtilityNotFinite, probability, sample_indices

from .conftest import camera_for, labels_of

U_SMALL = np.array([[0, 1, 2, 0, 5], [3, 0, 0.5, 4, 0], [0, 0, 6, 1.5, 2]], np.float32)


def test_probability_is_utility_over_its_sum():
    P = probability(U_SMALL)
    assert abs(P.sum() - 1) < 1e-12
    np.testing.assert_allclose(P, U_SMALL / U_SMALL.sum(), rtol=1e-7)
    assert not probability(np.zeros((2, 2), np.float32)).any()


def test_draws_with_replacement_follow_P_chi_square():
    rng = np.random.default_rng(7)
    n = 40_000
    draws = sample_indices(U_SMALL, n, rng, replace=True)
    counts = np.bincount(draws, minlength=U_SMALL.size)
    P = probability(U_SMALL).ravel()
    assert counts[P == 0].sum() == 0  # never a pixel with U = 0
    bins = P > 0  # every bin expects at least 40000 * 0.5 / 25 = 800 draws
    result = chisquare(counts[bins], n * P[bins])
    assert result.pvalue > 1e-3, result


def test_a_biased_sampler_would_fail_the_chi_square():
    # The same test on uniformly drawn positive pixels must reject: it has the power to see a wrong P.
    rng = np.random.default_rng(7)
    positive = np.flatnonzero(U_SMALL.ravel() > 0)
    counts = np.bincount(rng.choice(positive, 40_000), minlength=U_SMALL.size)
    P = probability(U_SMALL).ravel()
    assert chisquare(counts[P > 0], 40_000 * P[P > 0]).pvalue < 1e-6


def test_without_replacement_is_successive_sampling():
    # P(first = i, second = j) = p_i p_j / (1 - p_i) for i != j.
    U = np.array([[1.0, 2.0, 5.0]], np.float32)
    p = U.ravel() / U.sum()
    pairs = list(itertools.permutations(range(3), 2))
    expected = np.array([p[i] * p[j] / (1 - p[i]) for i, j in pairs])
    rng = np.random.default_rng(3)
    n = 3000
    seen = [tuple(sample_indices(U, 2, rng, replace=False).tolist()) for _ in range(n)]
    counts = np.array([seen.count(pair) for pair in pairs])
    assert counts.sum() == n
    assert chisquare(counts, n * expected).pvalue > 1e-3


def test_without_replacement_gives_distinct_positive_pixels_or_all_of_them():
    rng = np.random.default_rng(0)
    draws = sample_indices(U_SMALL, 8, rng, replace=False)
    assert len(set(draws.tolist())) == 8 and (U_SMALL.ravel()[draws] > 0).all()
    few = np.zeros((4, 4), np.float32)
    few[1, 2], few[3, 0] = 1.0, 1e-6  # two positive pixels, one holding almost all the mass
    assert sorted(sample_indices(few, 8, rng, replace=False).tolist()) == [6, 12]
    assert len(sample_indices(np.zeros((3, 3), np.float32), 8, rng, replace=False)) == 0


def test_invalid_depth_pixels_are_never_drawn():
    labels = labels_of(["ground ground ground ground"] * 4)
    depth = np.full(labels.shape, 5.0, np.float32)
    depth[:, 0], depth[:, 1], depth[0, 3] = 0.0, np.nan, 99.0
    sampler = Sampler(SamplerConfig(m=1000, replace=True, seed=1))
    selection = sampler.select(labels, depth, _classes(), camera_for(labels))
    drawn = set(map(tuple, selection.pixels.tolist()))
    assert drawn <= {(2, v) for v in range(4)} | {(3, v) for v in range(1, 4)}
    assert selection.P[depth != 5.0].sum() == 0


def test_a_utility_that_is_not_finite_is_a_dropped_frame_not_a_crash():
    """The codec refuses an infinite depth range; a core called in-process still holds against one."""
    labels = labels_of(["ground ground ground ground"] * 4)
    depth = np.full(labels.shape, np.inf, np.float32)
    camera = camera_for(labels).model_copy(update={"depth_max": np.inf})
    with pytest.raises(UtilityNotFinite):
        Sampler(SamplerConfig(m=8, seed=1)).select(labels, depth, _classes(), camera)
    with pytest.raises(ValidationError, match="depth_max"):
        camera_for(labels, depth_max=np.inf)


def test_doubtful_traversable_and_interest_pixels_draw_no_goal_and_attract_none():
    """The network's doubtful pixels (at class edges, far off) are ignored; obstacles keep their push."""
    labels = labels_of(["ground ground ground sign rock"] * 4)
    depth = np.full(labels.shape, 4.0, np.float32)
    confidence = np.ones(labels.shape, np.float32)
    confidence[:, 1], confidence[0, 0], confidence[:, 3], confidence[:, 4] = 0.5, np.nan, 0.2, 0.1
    sampler = Sampler(SamplerConfig(m=1000, replace=True, seed=2))
    gated = sampler.select(labels, depth, _classes(), camera_for(labels), confidence)
    assert set(map(tuple, gated.pixels.tolist())) <= {(0, v) for v in range(1, 4)} | {(2, v) for v in range(4)}
    assert gated.doubtful == 4 + 1 + 4  # column 1, the NaN, the sign; the rock is an obstacle
    certain = sampler.select(labels, depth, _classes(), camera_for(labels))
    assert certain.doubtful == 0 and (certain.U[:, 1] > 0).all()
    # the sign's pull is gone with it; the rock's push stays (c_b of eq. 1)
    plain = labels_of(["none none ground grass rock"] + ["ground none ground grass rock"] * 3)
    np.testing.assert_allclose(gated.U[:, 2], sampler.select(plain, depth, _classes(), camera_for(plain)).U[:, 2])
    off = Sampler(SamplerConfig(m=8, min_confidence=0.0)).select(labels, depth, _classes(), camera_for(labels), confidence)
    assert off.doubtful == 0 and off.U[1, 1] > 0


def test_a_confidence_image_of_another_size_is_a_dropped_frame():
    labels = labels_of(["ground ground"] * 2)
    with pytest.raises(FrameMismatch, match="confidence"):
        Sampler(SamplerConfig()).select(labels, np.ones((2, 2), np.float32), _classes(), camera_for(labels),
                                        np.ones((2, 3), np.float32))


def test_same_seed_same_pixels_and_uniform_mode():
    labels = labels_of(["ground ground rock grass"] * 3)
    depth = np.full(labels.shape, 3.0, np.float32)
    pick = lambda **kw: Sampler(SamplerConfig(**kw)).select(labels, depth, _classes(), camera_for(labels))  # noqa: E731
    assert np.array_equal(pick(seed=4).pixels, pick(seed=4).pixels)
    uniform = pick(mode="uniform", m=3)
    np.testing.assert_array_equal(uniform.U, np.tile([1.0, 1.0, 0.0, 0.0], (3, 1)))
    assert set(uniform.pixels[:, 0].tolist()) <= {0, 1}


def _classes():
    from schemas.classes import CLASSES

    return list(CLASSES)
