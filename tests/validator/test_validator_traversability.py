import numpy as np
import pytest
from validator_scenes import flat, ramp, surface, with_box

from services.validator.config import TraversabilitySettings
from services.validator.traversability import OBSTACLE, OFF_GROUND, SLOPE, UNOBSERVED, TraversabilityMap

ROBOT = np.zeros(3)


def grid(points, robot=ROBOT, **settings):
    m = TraversabilityMap(TraversabilitySettings(**settings))
    m.insert(points, robot)
    return m


def test_flat_ground_is_traversable():
    m = grid(flat())
    reasons = m.classify(np.array([[2.0, 1.0, 0.0], [-5.0, 4.0, 0.05], [7.0, -7.0, -0.1]]))
    assert reasons.tolist() == ["", "", ""]


def test_candidate_on_a_half_metre_box_is_an_obstacle():
    m = grid(with_box(flat(), 5.0, 0.0, 1.5, 0.5))
    on_top, beside, clear = [5.0, 0.0, 0.5], [5.0, 1.0, 0.0], [5.0, 3.0, 0.0]
    assert m.classify(np.array([on_top, beside, clear])).tolist() == [OBSTACLE, OBSTACLE, ""]


def test_candidate_floating_above_the_ground_is_off_ground():
    m = grid(flat())
    assert m.classify(np.array([[3.0, 0.0, 0.6], [3.0, 0.0, 0.2]])).tolist() == [OFF_GROUND, ""]


@pytest.mark.parametrize(("degrees", "expected"), [(10, ""), (25, SLOPE)])
def test_slope_limit(degrees, expected):
    m = grid(ramp(degrees))
    z = 3.0 * np.tan(np.radians(degrees))
    assert m.classify(np.array([[5.0, 0.0, z], [-2.0, 0.0, 0.0]])).tolist() == [expected, ""]


def test_slope_limit_is_configurable():
    m = grid(ramp(25), max_slope_deg=30)
    assert m.classify(np.array([[5.0, 0.0, 3.0 * np.tan(np.radians(25))]])).tolist() == [""]


def test_unobserved_policy():
    points = flat(extent=4.0)
    outside_scan = np.array([[8.0, 0.0, 0.0], [30.0, 0.0, 0.0]])  # in the window, and outside it
    assert grid(points, unobserved="accept").classify(outside_scan).tolist() == ["", ""]
    assert grid(points, unobserved="reject").classify(outside_scan).tolist() == [UNOBSERVED, UNOBSERVED]
    empty = TraversabilityMap(TraversabilitySettings(unobserved="reject"))
    assert empty.classify(np.array([[1.0, 0.0, 0.0]])).tolist() == [UNOBSERVED]


def test_unobserved_candidate_next_to_an_observed_obstacle_is_still_rejected():
    points = with_box(flat(extent=4.0), 3.0, 0.0, 1.0, 0.5)
    m = grid(points[points[:, 0] < 3.6], unobserved="accept")  # the far half of the box is unseen
    assert m.classify(np.array([[3.8, 0.0, 0.0]])).tolist() == [OBSTACLE]


def test_overhead_returns_are_ignored():
    ceiling = surface(lambda x, y: np.full_like(x, 4.0), extent=8.0)
    m = grid(np.vstack([flat(extent=8.0), ceiling]))
    assert m.classify(np.array([[3.0, 0.0, 0.0]])).tolist() == [""]


def test_window_follows_the_robot_and_keeps_what_it_saw():
    m = grid(with_box(flat(extent=6.0), 3.0, 0.0, 1.5, 0.5))
    m.insert(np.zeros((0, 3)), np.array([5.0, 2.0, 0.0]))
    assert m.classify(np.array([[3.0, 0.0, 0.5], [1.0, 2.0, 0.0]])).tolist() == [OBSTACLE, ""]
    m.insert(np.zeros((0, 3)), np.array([100.0, 0.0, 0.0]))
    assert m.classify(np.array([[100.0, 1.0, 0.0]])).tolist() == [""]  # nothing known there: accepted
    assert not np.isfinite(m.zmin).any()


def test_map_update_ignores_non_finite_points():
    ground = flat(extent=3.0)
    m = TraversabilityMap(TraversabilitySettings())
    assert m.insert(np.vstack([ground, [[np.nan, 0.0, 0.0], [1.0, np.inf, 0.0]]]), ROBOT) == len(ground)
    assert m.classify(np.array([[1.0, 1.0, 0.0]])).tolist() == [""]


def test_candidate_in_a_canopy_over_an_unobserved_gap_is_off_ground():
    points = flat()
    gap = (np.abs(points[:, 0] - 6.0) < 0.6) & (np.abs(points[:, 1]) < 0.6)  # between two LiDAR rings
    m = grid(points[~gap], unobserved="accept")
    canopy, on_the_ground = [6.0, 0.0, 3.5], [6.0, 0.0, 0.1]
    assert m.classify(np.array([canopy, on_the_ground])).tolist() == [OFF_GROUND, ""]
    wide = (np.abs(points[:, 0] - 12.0) < 3.0) & (np.abs(points[:, 1]) < 3.0)  # rings 6 m apart at 12 m
    m = grid(points[~wide], unobserved="accept")
    assert m.classify(np.array([[12.0, 0.0, 2.7], [12.0, 0.0, 0.2]])).tolist() == [OFF_GROUND, ""]
    far_from_any_return = np.array([[6.0, 0.0, 1.5]])  # no ground known near it, and not too high
    assert grid(flat(extent=2.0), unobserved="accept").classify(far_from_any_return).tolist() == [""]


def test_candidate_as_high_above_the_robot_as_ignored_overhead_returns_is_off_ground():
    m = grid(flat(extent=2.0), unobserved="accept")  # nothing observed near the candidates
    canopy_near, canopy_far, hill_far = [6.0, 0.0, 2.5], [20.0, 0.0, 3.6], [20.0, 0.0, 3.3]
    # the limit is overhead_clearance + overhead_ratio * horizontal: 2.1 m at 6 m, 3.5 m at 20 m
    assert m.classify(np.array([canopy_near, canopy_far, hill_far])).tolist() == [OFF_GROUND, OFF_GROUND, ""]
