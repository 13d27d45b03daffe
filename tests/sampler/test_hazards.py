import numpy as np

from schemas.classes import CLASS_ID, CLASSES
from services.sampler.config import SamplerConfig
from services.sampler.hazards import hazard_pixels, one_per_cell
from services.sampler.utility import role_table

MUD_TABLE = role_table(CLASSES, SamplerConfig()).hazard


def test_hazard_pixels_are_the_hazard_class_on_the_stride_grid_with_valid_depth():
    labels = np.full((8, 10), CLASS_ID["ground"], np.uint8)
    labels[2:6, 4:8] = CLASS_ID["mud"]
    depth = np.full(labels.shape, 5.0, np.float32)
    depth[5, 5] = np.nan
    depth[3, 7] = 50.0  # beyond the range
    pixels, z = hazard_pixels(labels, depth, MUD_TABLE, (0.2, 20.0), stride=2)
    assert sorted(map(tuple, pixels.tolist())) == [(5, 3), (7, 5)]  # (u, v): (5, 5) NaN depth, (7, 3) too far
    assert z.tolist() == [5.0, 5.0]
    pixels, _ = hazard_pixels(labels, depth, MUD_TABLE, (0.2, 20.0), stride=1)
    assert len(pixels) == 16 - 2 and all(labels[v, u] == CLASS_ID["mud"] for u, v in pixels)


def test_no_hazard_classes_configured_gives_no_pixels():
    labels = np.full((4, 4), CLASS_ID["mud"], np.uint8)
    table = role_table(CLASSES, SamplerConfig(hazards=[])).hazard
    pixels, z = hazard_pixels(labels, np.ones((4, 4), np.float32), table, (0.2, 20.0), stride=1)
    assert pixels.shape == (0, 2) and z.shape == (0,)


def test_one_point_is_kept_per_cell_in_the_given_order():
    points = np.array([[0.1, 0.1, 0.0], [0.2, 0.05, 1.0], [0.3, 0.1, 0.0], [-0.1, 0.1, 0.0], [0.12, 0.2, 5.0]])
    kept = one_per_cell(points, 0.25)
    np.testing.assert_array_equal(kept, points[[0, 2, 3]])
    assert one_per_cell(np.zeros((0, 3)), 0.25).shape == (0, 3)


def test_compiled_grid_pass_equals_the_numpy_masks_on_random_frames():
    rng = np.random.default_rng(3)
    for h, w, stride in ((48, 64, 2), (31, 17, 3), (1, 1, 2), (5, 9, 1)):
        labels = rng.integers(0, len(CLASSES), (h, w)).astype(np.uint8)
        depth = rng.uniform(0.0, 25.0, (h, w)).astype(np.float32)
        depth[rng.random((h, w)) < 0.1] = np.nan
        pixels, z = hazard_pixels(labels, depth, MUD_TABLE, (0.2, 20.0), stride)
        f = stride // 2
        ids, zs = labels[f::stride, f::stride], depth[f::stride, f::stride]
        with np.errstate(invalid="ignore"):
            v, u = np.nonzero(MUD_TABLE[ids] & (zs >= 0.2) & (zs <= 20.0))
        np.testing.assert_array_equal(pixels, np.column_stack([u * stride + f, v * stride + f]))
        np.testing.assert_array_equal(z, zs[v, u])
