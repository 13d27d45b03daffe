"""The planner's use of the explored and taboo mirrors (the mirrors themselves: tests/foundation/test_regions.py)."""

import numpy as np

from schemas.regions import TabooRegions
from services.planner.core import Planner, PlannerParams


def planner_with(points) -> Planner:
    planner = Planner(PlannerParams(solution_limit=20, merge_radius=0))
    planner.set_robot(np.zeros(3))
    planner.add_waypoints(np.array(points, dtype=float), np.ones(len(points)), stamp=1.0)
    planner.solve()
    return planner


def test_planner_removes_explored_waypoints_and_rejects_new_ones():
    planner = planner_with([[0.2, 0.2, 0.0], [5.0, 5.0, 0.0], [9.0, 0.0, 0.0]])
    removed = planner.update_explored(1.0, np.array([[0, 0, 0], [9, 0, 0]]), full=False)
    assert removed == [0, 2]
    assert planner.order == [1]
    result, rejected = planner.add_waypoints(np.array([[9.5, 0.5, 0.5], [20.0, 0, 0]]), np.ones(2), stamp=2.0)
    assert rejected["explored"] == 1 and result.added == [3]


def test_planner_checks_the_point_voxel_only():
    planner = planner_with([[5.0, 5.0, 0.0]])
    planner.update_explored(1.0, np.array([[0, 0, -1]]), full=False)
    _, rejected = planner.add_waypoints(np.array([[0.5, 0.5, 0.1]]), np.ones(1), stamp=2.0)
    assert rejected["explored"] == 0  # no z tolerance: the voxel below does not count


def test_planner_removes_taboo_waypoints_while_active():
    planner = planner_with([[10.0, 0, 0], [20.0, 0, 0]])
    planner.tick(5.0)
    assert planner.update_taboo(TabooRegions([[10.0, 1.0, 0]], [1.5], [30.0])) == [0]
    _, rejected = planner.add_waypoints(np.array([[10.5, 0, 0]]), np.ones(1), stamp=6.0)
    assert rejected["taboo"] == 1
    planner.tick(31.0)  # the taboo expired: the same place is welcome again
    result, rejected = planner.add_waypoints(np.array([[10.5, 0, 0]]), np.ones(1), stamp=31.0)
    assert rejected["taboo"] == 0 and len(result.added) == 1


def test_non_finite_points_are_rejected():
    planner = planner_with([[1.0, 0, 0]])
    result, rejected = planner.add_waypoints(np.array([[np.nan, 0, 0], [3.0, 0, 0]]), np.array([1.0, np.inf]), 2.0)
    assert rejected["not_finite"] == 2 and result.added == []


def test_the_heading_weight_makes_a_goal_behind_the_robot_cost_its_turn():
    ahead, behind = [3.0, 0.0, 0.0], [-2.0, 0.0, 0.0]  # behind first is 1 m shorter: 2 + 5 against 3 + 5
    for weight, first in ((0.0, behind), (1.0, ahead)):  # 1 m/rad: turning back costs pi m more
        planner = Planner(PlannerParams(solution_limit=20, merge_radius=0, heading_weight=weight))
        planner.set_robot(np.zeros(3), yaw=0.0)
        planner.add_waypoints(np.array([ahead, behind]), np.ones(2), stamp=0.0)
        assert planner.solve().points[0].tolist() == first
    planner.set_robot(np.zeros(3), yaw=np.pi)  # facing the other way, the near goal is ahead again
    assert planner.solve().points[0].tolist() == behind
