import numpy as np
import pytest

from services.planner.goal_list import GoalList


def fill(goals: GoalList, rng, batches: int, size: int = 8):
    for b in range(batches):
        goals.add(rng.uniform(0, 100, (size, 3)), rng.uniform(0, 1, size), stamp=float(b))


def test_bound_is_never_exceeded(rng):
    goals = GoalList(max_nodes=100)
    for b in range(60):
        n = int(rng.integers(1, 30))
        result = goals.add(rng.uniform(0, 500, (n, 3)), rng.uniform(0, 1, n), stamp=float(b))
        assert len(goals) <= 100
        assert len(goals.matrix.sub([w.slot for w in goals.waypoints()])) == len(goals) + 1
        if b % 7 == 0:
            goals.remove([w.id for w in goals.waypoints()[:5]])
    assert len(goals) == 100
    assert result.dropped  # the list was full, something had to go


def test_oldest_are_dropped_first(rng):
    goals = GoalList(max_nodes=20, drop_policy="oldest")
    fill(goals, rng, batches=4, size=8)  # ids 0..31
    assert [w.id for w in goals.waypoints()] == list(range(12, 32))


def test_head_of_the_plan_is_never_dropped(rng):
    goals = GoalList(max_nodes=10)
    fill(goals, rng, batches=1, size=10)
    result = goals.add(rng.uniform(0, 100, (5, 3)), np.ones(5), stamp=1.0, protect=0)
    assert 0 in goals
    assert result.dropped == [1, 2, 3, 4, 5]


def test_lowest_utility_is_dropped_first(rng):
    goals = GoalList(max_nodes=4, drop_policy="lowest_utility")
    goals.add(rng.uniform(0, 100, (4, 3)), np.array([0.9, 0.1, 0.5, 0.1]), stamp=0.0)
    result = goals.add(rng.uniform(0, 100, (2, 3)), np.array([0.05, 0.8]), stamp=1.0)
    assert sorted(result.dropped) == [1, 4]  # the new 0.05 and the older of the two 0.1
    assert [w.id for w in goals.waypoints()] == [0, 2, 3, 5]
    assert result.added == [5]


def test_farthest_is_dropped_first():
    goals = GoalList(max_nodes=3, drop_policy="farthest")
    goals.matrix.set_robot(np.zeros(3))
    goals.add(np.array([[1.0, 0, 0], [50.0, 0, 0], [2.0, 0, 0]]), np.ones(3), stamp=0.0)
    result = goals.add(np.array([[3.0, 0, 0]]), np.ones(1), stamp=1.0)
    assert result.dropped == [1]


def test_merge_radius_dedupes_against_kept_and_same_batch():
    goals = GoalList(max_nodes=10, merge_radius=1.0)
    goals.add(np.array([[0.0, 0, 0]]), np.ones(1), stamp=0.0)
    result = goals.add(np.array([[0.5, 0, 0], [5.0, 0, 0], [5.4, 0, 0], [2.0, 0, 0]]), np.ones(4), stamp=1.0)
    assert result.merged == 2
    assert [w.point[0] for w in goals.waypoints()] == [0.0, 5.0, 2.0]


def test_the_merge_radius_grows_with_the_fill_so_a_filling_list_takes_waypoints_farther_apart():
    goals = GoalList(max_nodes=4, merge_radius=1.0, merge_growth=3.0)
    goals.add(np.array([[0.0, 0, 0], [10.0, 0, 0]]), np.ones(2), stamp=0.0)
    assert goals.current_merge_radius() == 1.0  # up to half full, as set
    goals.add(np.array([[20.0, 0, 0]]), np.ones(1), stamp=1.0)
    assert goals.current_merge_radius() == pytest.approx(2.0)  # three quarters: halfway to 3 m
    result = goals.add(np.array([[11.5, 0, 0], [30.0, 0, 0]]), np.ones(2), stamp=2.0)  # 1.5 m off a kept one
    assert result.merged == 1 and result.dropped == []
    assert [w.point[0] for w in goals.waypoints()] == [0.0, 10.0, 20.0, 30.0]
    fixed = GoalList(max_nodes=4, merge_radius=1.0)
    fixed.add(np.array([[0.0, 0, 0], [10.0, 0, 0], [20.0, 0, 0], [11.5, 0, 0]]), np.ones(4), stamp=0.0)
    assert len(fixed) == 4 and fixed.current_merge_radius() == 1.0


def test_a_full_list_merges_its_closest_pair_and_keeps_a_goal_near_every_place_it_took_in():
    rng = np.random.default_rng(3)  # the robot sees 6 waypoints at each of 30 places 10 m apart
    batches = np.array([[10.0 * b, 0, 0] for b in range(30)])[:, None, :] + rng.uniform(-3, 3, (30, 6, 3))
    merging, dropping = GoalList(max_nodes=20, merge_when_full=True), GoalList(max_nodes=20)
    for b, batch in enumerate(batches):
        assert merging.add(batch, np.ones(6), stamp=float(b)).dropped == []
        dropping.add(batch, np.ones(6), stamp=float(b))
        assert len(merging) == len(dropping) <= 20

    def farthest_from_a_goal(goals):
        taken = batches.reshape(-1, 3)
        return np.linalg.norm(taken[:, None, :] - goals.points()[None, :, :], axis=2).min(axis=1).max()

    assert [w.id for w in dropping.waypoints()] == list(range(160, 180))  # the oldest went, their regions too
    assert farthest_from_a_goal(merging) < 20.0 < 200.0 < farthest_from_a_goal(dropping)


def test_the_newer_of_the_closest_pair_goes_unless_it_is_the_head():
    goals = GoalList(max_nodes=3, merge_when_full=True)
    goals.add(np.array([[0.0, 0, 0], [10.0, 0, 0], [30.0, 0, 0]]), np.ones(3), stamp=0.0)
    result = goals.add(np.array([[12.0, 0, 0]]), np.ones(1), stamp=1.0)
    assert result.merged_full == [3] and result.added == [] and result.dropped == []
    result = goals.add(np.array([[8.5, 0, 0]]), np.ones(1), stamp=2.0, protect=4)
    assert result.merged_full == [1] and result.added == [4]  # the head stays, its older neighbour goes
    assert [w.point[0] for w in goals.waypoints()] == [0.0, 30.0, 8.5]


def test_waypoints_keep_id_stamp_and_utility(rng):
    goals = GoalList(max_nodes=10, merge_radius=0)
    goals.add(rng.uniform(0, 9, (2, 3)), np.array([0.2, 0.7]), stamp=3.5)
    goals.add(rng.uniform(0, 9, (1, 3)), np.array([0.4]), stamp=4.0)
    goals.remove([0])
    assert [(w.id, w.stamp, w.utility) for w in goals.waypoints()] == [
        (1, 3.5, pytest.approx(0.7)), (2, 4.0, pytest.approx(0.4))
    ]
    assert goals.next_id == 3
