"""Each term of eq. (1) against values worked out by hand on tiny label images (ours and the reference)."""

import math

import numpy as np

from schemas.classes import CLASS_ID, CLASSES
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler

from .conftest import camera_for, labels_of

A, B = 0.955, 1.3693  # chamfer steps: along a row or column, diagonal
E = math.e


def cfg(**kw) -> SamplerConfig:
    return SamplerConfig(**kw)


def test_neighbour_term_counts_traversable_8_neighbours_and_the_border_as_not_traversable(check):
    labels = labels_of(["ground ground ground"] * 3)
    check(labels, 1.0, cfg(c_d=0), 3.0 * np.array([[3, 5, 3], [5, 8, 5], [3, 5, 3]]))
    mixed = labels_of(["ground ground grass", "ground ground ground"])
    check(mixed, 1.0, cfg(c_d=0), [[9, 12, 0.5], [9, 12, 6]])
    check(labels_of(["ground"]), 1.0, cfg(c_d=0), [[0.0]])


def test_traversable_neighbours_without_depth_still_count(check):
    labels = labels_of(["ground ground ground", "ground ground ground"])
    depth = np.array([[np.nan, 1.0, np.nan], [np.nan, np.nan, np.nan]])
    check(labels, depth, cfg(), [[0, 3 * 5 + 8 * 1.0, 0], [0, 0, 0]])


def test_per_class_c_a(check):
    labels = labels_of(["trail ground"])
    config = cfg(c_d=0, roles=cfg().roles | {"trail": {"role": "traversable", "c_a": 1.0}})
    check(labels, 1.0, config, [[1.0, 3.0]])


def test_one_obstacle_pixel_penalises_by_c_b_over_distance_squared(check):
    labels = labels_of(["ground ground ground", "ground rock ground", "ground ground ground"])
    edge, corner = 80 - 5 / A**2, 80 - 5 / B**2
    check(labels, 10.0, cfg(c_a=0), [[corner, edge, corner], [edge, 0, edge], [corner, edge, corner]])
    row = labels_of(["rock ground ground ground ground"])
    check(row, 10.0, cfg(c_a=0), [[0] + [80 - 5 / (n * A) ** 2 for n in range(1, 5)]])
    knight = labels_of(["rock ground ground", "ground ground ground"])
    check(knight, 10.0, cfg(c_a=0), [[0, 80 - 5 / A**2, 80 - 5 / (2 * A) ** 2],
                                     [80 - 5 / A**2, 80 - 5 / B**2, 80 - 5 / (A + B) ** 2]])


def test_the_distance_metric_setting_reaches_the_utility(check):
    # The same rock and sign, hand-worked with the steps of each metric: 1 and sqrt(2) are the longer,
    # so the rock's penalty and the sign's reward both shrink.
    knight = labels_of(["rock ground ground", "ground ground ground"])
    quasi = cfg(c_a=0, distance_metric="quasi_euclidean")
    expected = [[0, 80 - 5, 80 - 5 / 2**2], [80 - 5, 80 - 5 / 2, 80 - 5 / (1 + math.sqrt(2)) ** 2]]
    ours = check(knight, 10.0, quasi, expected)
    default = Sampler(cfg(c_a=0)).utility_map(knight, np.full(knight.shape, 10.0, np.float32), list(CLASSES),
                                              camera_for(knight))
    assert (ours[knight != CLASS_ID["rock"]] > default[knight != CLASS_ID["rock"]]).all()
    row = labels_of(["sign ground ground ground"])
    ours = check(row, 10.0, quasi, [[0] + [80 + math.exp(1 - 0.2 * n) for n in (1, 2, 3)]])
    assert (ours[0, 1:] < np.array([80 + math.exp(1 - 0.2 * n * A) for n in (1, 2, 3)])).all()


def test_two_obstacle_classes_each_with_its_own_c_b_add_up(check):
    labels = labels_of(["rock ground ground ground wall"])
    config = cfg(c_a=0, roles=cfg().roles | {"wall": {"role": "obstacle", "c_b": 2.0}})
    expected = [0] + [80 - 5 / (n * A) ** 2 - 2 / ((4 - n) * A) ** 2 for n in (1, 2, 3)] + [0]
    check(labels, 10.0, config, [expected])


def test_c_b_scale_multiplies_every_obstacle_weight(check):
    labels = labels_of(["rock ground ground ground wall"])
    roles = {"wall": {"role": "obstacle", "c_b": 2.0}}
    expected = [0] + [80 - 0.5 * (5 / (n * A) ** 2 + 2 / ((4 - n) * A) ** 2) for n in (1, 2, 3)] + [0]
    check(labels, 10.0, cfg(c_a=0, c_b_scale=0.5, roles=roles), [expected])
    check(labels, 10.0, cfg(c_a=0, c_b_scale=0.0, roles=roles), [[0, 80, 80, 80, 0]])


def test_two_pixels_of_one_class_count_once_by_the_nearest(check):
    labels = labels_of(["rock ground ground rock"])
    check(labels, 10.0, cfg(c_a=0), [[0, 80 - 5 / A**2, 80 - 5 / A**2, 0]])


def test_absent_classes_contribute_nothing(check):
    # Six obstacle classes and an interest class are configured; none is in view.
    labels = labels_of(["ground ground", "ground ground"])
    ours = check(labels, 2.0, cfg(), np.full((2, 2), 3 * 3 + 8 * 2.0))
    assert np.isfinite(ours).all()


def test_object_of_interest_rewards_exp_of_one_minus_c_c_distance(check):
    labels = labels_of(["sign ground ground ground"])
    check(labels, 10.0, cfg(c_a=0), [[0] + [80 + math.exp(1 - 0.2 * n * A) for n in (1, 2, 3)]])
    check(labels, 10.0, cfg(c_a=0, c_c=1.0), [[0] + [80 + math.exp(1 - n * A) for n in (1, 2, 3)]])


def test_a_traversable_class_can_also_be_the_object_of_interest(check):
    labels = labels_of(["trail ground ground"])
    config = cfg(c_a=0, roles=cfg().roles | {"trail": {"role": "traversable", "interest": True}})
    check(labels, 10.0, config, [[80 + E, 80 + math.exp(1 - 0.2 * A), 80 + math.exp(1 - 0.4 * A)]])


def test_depth_term_follows_a_ramp_and_invalid_depth_is_never_usable(check):
    labels = labels_of(["ground ground ground ground ground"])
    check(labels, np.array([[1, 2, 3, 4, 5]]), cfg(c_a=0), [[8, 16, 24, 32, 40]])
    check(labels, np.array([[1, 2, 3, 4, 5]]), cfg(c_a=0, max_depth=3.0), [[8, 16, 24, 0, 0]])
    invalid = np.array([[0.0, np.nan, 25.0, 0.05, np.inf]])  # none, NaN, beyond 20 m, below 0.1 m, inf
    check(labels, invalid, cfg(), np.zeros((1, 5)))
    check(labels_of(["grass grass"]), np.array([[np.nan, 1.0]]), cfg(), [[0, 0.5]])


def test_rectification_clips_negative_utility_to_zero(check):
    labels = labels_of(["rock ground ground"])
    assert 8 * 0.5 - 5 / A**2 < 0  # the raw value next to the rock is negative
    check(labels, 0.5, cfg(c_a=0), [[0, 0, 4 - 5 / (2 * A) ** 2]])


def test_baseline_interest_ignored_and_obstacle_pixels(check):
    labels = labels_of(["grass rock vegetation", "none sign ground"])
    roles = cfg().roles | {"vegetation": {"role": "baseline", "value": 1.0}}
    ground = 16 - 5 / B**2 + math.exp(1 - 0.2 * A)  # no traversable neighbour, rock diagonal, sign beside
    check(labels, 2.0, cfg(roles=roles), [[0.5, 0, 1.0], [0, 0, ground]])
    check(labels, 2.0, cfg(roles=roles | {"sign": {"role": "interest", "value": 0.25}}), [[0.5, 0, 1.0], [0, 0.25, ground]])


def test_unknown_names_and_ids_beyond_the_table_get_the_fallback_role(check):
    labels = np.array([[0, 1, 2]], np.uint8)  # 0 ground, 1 "lava" (no role), 2 beyond the table
    config = cfg(unknown_class_role={"role": "baseline", "value": 0.7})
    check(labels, 2.0, config, [[16, 0.7, 0.7]], classes=["ground", "lava"])
    selection = Sampler(config).select(labels, np.full((1, 3), 2.0, np.float32), ["ground", "lava"], camera_for(labels))
    assert selection.unknown_present == ("lava",)
    assert selection.ids_beyond_table
