"""The numba kernels against the reference where they are easy to get wrong: several obstacle classes
(present or not), interest sets, invalid depth, image borders, tiny images, no drive pixels."""

import numpy as np
import pytest

from schemas.classes import CLASS_ID, CLASSES
from services.sampler.config import SamplerConfig
from services.sampler.utility import STEPS, distance_to, exp_tables, fixed_point

from .conftest import both_utilities

OBSTACLES = [CLASS_ID[n] for n in ("mud", "rock", "wall", "door", "tree_trunk", "ceiling")]
DRIVE = [CLASS_ID[n] for n in ("ground", "trail", "tunnel_floor")]
OTHER = [CLASS_ID[n] for n in ("grass", "sign", "none")]
CONFIGS = {
    "paper defaults": {},
    "per-class weights and an interest set": {
        "c_c": 0.05, "roles": {"trail": {"role": "traversable", "c_a": 1.5, "interest": True},
                               "rock": {"role": "obstacle", "c_b": 9.0, "interest": True}, "door": {"role": "obstacle", "c_b": 0.0}}},
    "steep interest": {"c_c": 3.0},
}


def speckled(rng: np.random.Generator, shape, obstacles) -> np.ndarray:
    """Drive classes with a few pixels and blocks of the given obstacle classes and of the others."""
    labels = rng.choice(DRIVE, shape).astype(np.uint8)
    for ids in (obstacles, OTHER):
        for _ in range(int(rng.integers(0, 4))):
            y, x = rng.integers(0, shape[0]), rng.integers(0, shape[1])
            labels[y : y + int(rng.integers(1, 6)), x : x + int(rng.integers(1, 6))] = rng.choice(ids)
        noise = rng.random(shape) < 0.01
        labels[noise] = rng.choice(ids, int(noise.sum()))
    return labels


def holes(rng: np.random.Generator, shape) -> np.ndarray:
    depth = rng.uniform(0.05, 22.0, shape).astype(np.float32)  # some outside [0.1, 20]
    invalid = rng.random(shape) < 0.05
    depth[invalid] = rng.choice([0.0, np.nan, np.inf], int(invalid.sum()))
    return depth


@pytest.mark.parametrize("name", CONFIGS)
@pytest.mark.parametrize("seed", range(6))
def test_several_obstacle_classes_some_absent(name, seed):
    rng = np.random.default_rng(seed)
    shape = tuple(int(n) for n in rng.integers(5, 70, 2))
    labels = speckled(rng, shape, rng.choice(OBSTACLES, int(rng.integers(1, 5)), replace=False))
    ours, ref = both_utilities(labels, holes(rng, shape), SamplerConfig(**CONFIGS[name]))
    np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-4)


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (2, 2)])
@pytest.mark.parametrize("seed", range(3))
def test_single_pixel_rows_and_columns(shape, seed):
    rng = np.random.default_rng(seed)
    labels = rng.choice(DRIVE + OBSTACLES[:2] + OTHER, shape).astype(np.uint8)
    for name in CONFIGS:
        ours, ref = both_utilities(labels, rng.uniform(0.2, 20.0, shape), SamplerConfig(**CONFIGS[name]))
        np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-4)


def test_classes_only_on_the_border_and_beyond_the_drive_rows():
    labels = np.full((30, 40), CLASS_ID["ground"], np.uint8)
    labels[0, :] = CLASS_ID["wall"]  # above every drive row
    labels[:, -1] = CLASS_ID["rock"]
    labels[-1, 0] = CLASS_ID["sign"]
    depth = np.full(labels.shape, 5.0, np.float32)
    depth[-6:] = np.nan  # drive rows end above the sign's row
    ours, ref = both_utilities(labels, depth, SamplerConfig())
    np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-4)
    assert ours[-6:].max() == 0 and ours[:-6].min() >= 0


def test_no_drive_pixel_leaves_only_the_fixed_utilities():
    labels = np.full((8, 8), CLASS_ID["grass"], np.uint8)
    labels[2:4] = CLASS_ID["ground"]
    depth = np.full(labels.shape, 3.0, np.float32)
    depth[2:4] = 0.0
    ours, ref = both_utilities(labels, depth, SamplerConfig())
    np.testing.assert_array_equal(ours, ref)
    assert set(np.unique(ours)) == {0.0, 0.5}


def test_depth_limits_compare_like_numpy():
    # 0.1 is not a float32: a depth of float32(0.1) > 0.1 is valid, the float32 below it is not.
    labels = np.full((3, 3), CLASS_ID["ground"], np.uint8)
    depth = np.full(labels.shape, np.float32(0.1), np.float32)
    depth[1, 1] = np.nextafter(np.float32(0.1), np.float32(0))
    ours, ref = both_utilities(labels, depth, SamplerConfig())
    np.testing.assert_allclose(ours, ref, rtol=1e-6)
    assert ours[1, 1] == 0 and ours[0, 0] > 0


@pytest.mark.parametrize("metric", STEPS)
def test_fixed_point_keeps_every_distance_below_inf(metric):
    for size in range(1, 20001):
        shift, axial, diagonal = fixed_point(size, size, metric)
        assert size * int(diagonal) < 2**30 and shift >= 10
        assert int(axial) <= int(diagonal) <= 2 * int(axial)  # the kernels' four sweeps need it
    shift, axial, diagonal = fixed_point(480, 640, metric)
    assert shift == 20
    # 20 fraction bits: each step within 2^-21 of its value (sqrt(2): 1482910 / 2^20)
    assert np.abs(np.array([axial, diagonal]) * 2.0**-shift - STEPS[metric]).max() <= 2.0**-21


@pytest.mark.parametrize("c_c", [0.0, 0.2, 5.0])
def test_exp_tables_give_the_interest_term(c_c):
    shift = 20
    ta, tb, tc = exp_tables(c_c, shift)
    v = np.random.default_rng(0).integers(0, 500 << shift, 2000)
    v[:3] = [0, 1, (1 << shift) - 1]
    product = ta[v >> shift] * tb[(v >> 10) & (len(tb) - 1)] * tc[v & 1023]
    exact = np.exp(1 - c_c * v * 2.0**-shift)
    kept = product > 0  # 0 only where the term is under e^(-87 + c_c): 0 to float32 precision
    np.testing.assert_allclose(product[kept], exact[kept], rtol=1e-12)
    assert (exact[~kept] <= np.exp(-87.0 + c_c)).all() and (exact > np.exp(-87.0 + c_c)).sum() <= kept.sum()
    assert (product[kept] >= np.finfo(np.float32).tiny).all()


@pytest.mark.parametrize("metric", STEPS)
@pytest.mark.parametrize("seeds", [1, 5, 40])
def test_distance_to_is_the_closed_form_minimised_over_the_seeds(metric, seeds):
    # From one seed the chamfer distance is a (max - min) + b min of |dx|, |dy|; from several, the least.
    rng = np.random.default_rng(seeds)
    target = np.zeros((47, 131), bool)
    target[rng.integers(0, 47, seeds), rng.integers(0, 131, seeds)] = True
    a, b = STEPS[metric]
    dy, dx = (np.abs(g[..., None] - s) for g, s in zip(np.mgrid[:47, :131], np.nonzero(target), strict=True))
    expected = (a * (np.maximum(dx, dy) - np.minimum(dx, dy)) + b * np.minimum(dx, dy)).min(axis=-1)
    np.testing.assert_allclose(distance_to(target, metric), expected, rtol=1e-6)
    assert len(CLASSES) > max(OBSTACLES)
