"""The next-best-view baseline: routes over the free grid, the 3-D map of what the LiDAR has seen, the
unseen volume a view would see, and the choice of the view."""

import numpy as np

from services.frontier.config import FrontierConfig
from services.frontier.grid import FREE, OCCUPIED, UNKNOWN, Costmap
from services.frontier.nbv import Routes, next_best_view
from services.frontier.voxels import VoxelMap

CFG = FrontierConfig(strategy="next_best_view", extent=120.0)
SENSOR = np.array([0.0, 0.0, CFG.sensor_height])


def _maps(unknown_beyond_y: float | None = None) -> tuple[Costmap, VoxelMap]:
    """A flat, free, reachable site: everything known, or unknown beyond a y in the views' heights."""
    costmap = Costmap(np.zeros(2), CFG.extent, CFG.cell_size)
    costmap.state[:] = FREE
    costmap.zmin[:] = 0.0
    voxels = VoxelMap(SENSOR, CFG)
    voxels.state[:] = FREE
    if unknown_beyond_y is not None:
        j = voxels.index(np.array([0.0, unknown_beyond_y, 0.0]))[1]
        voxels.state[:, j:, :] = UNKNOWN
    return costmap, voxels


def test_routes_go_round_a_wall_through_its_gap_and_a_waypoint_stays_on_the_route():
    ok = np.ones((40, 40), bool)
    ok[20, :35] = False  # a wall with a gap at its right end
    routes = Routes(ok, np.array([10, 5]), 0.5)
    assert routes.distance[30, 5] > 2 * 0.5 * 20  # round by the gap at columns 35..39
    assert np.isinf(Routes(ok & (np.arange(40) < 35)[None, :], np.array([10, 5]), 0.5).distance[30, 5])
    waypoint = routes.towards(np.array([30, 5]), 8.0)
    assert 7.0 < routes.distance[tuple(waypoint)] <= 8.0
    assert waypoint[0] < 20  # still on the near side of the wall, heading for the gap
    assert np.array_equal(routes.towards(np.array([12, 6]), 8.0), [12, 6])  # within reach: the cell itself


def test_a_return_occupies_its_voxel_and_frees_the_way_to_it():
    voxels = VoxelMap(SENSOR, CFG)
    wall = np.array([[6.0, 0.2, 1.0]])
    voxels.update(wall, SENSOR)
    assert voxels.state[tuple(voxels.index(wall[0]))] == OCCUPIED
    assert voxels.state[tuple(voxels.index(np.array([3.0, 0.1, 0.875])))] == FREE  # on the ray
    assert voxels.state[tuple(voxels.index(np.array([3.0, 3.0, 0.875])))] == UNKNOWN  # off it
    voxels.update(np.array([[np.nan, 0.0, 0.0], [500.0, 0.0, 0.0]]), SENSOR)  # NaN and beyond range: nothing
    assert (voxels.state == OCCUPIED).sum() == 1


def test_a_view_counts_the_unknown_it_sees_between_the_ground_and_its_height_and_no_more():
    voxels = VoxelMap(SENSOR, CFG)
    everything = voxels.gain(SENSOR[None])[0]
    assert everything > 100.0
    assert voxels.unseen_near(SENSOR[None])[0] >= everything  # the cheap bound holds
    voxels.state[:] = FREE
    assert voxels.gain(SENSOR[None])[0] == 0.0  # nothing left to see
    voxels.state[:] = UNKNOWN
    ijk = np.stack(np.meshgrid(*[np.arange(n) for n in voxels.state.shape], indexing="ij"), -1)
    centres = voxels.origin + (ijk + 0.5) * voxels.voxel
    ring = np.hypot(centres[..., 0], centres[..., 1])
    voxels.state[(ring > 4.0) & (ring < 4.6)] = OCCUPIED  # a round wall 4 m out
    walled = voxels.gain(SENSOR[None])[0]
    assert 0 < walled < 0.2 * everything  # what lies beyond the wall is out of sight
    voxels.state[centres[..., 2] < 3.5] = FREE
    assert voxels.gain(SENSOR[None])[0] == 0.0  # unknown only above view_height: not counted
    voxels.state[:] = UNKNOWN
    voxels.unseeable[:] = True
    assert voxels.gain(SENSOR[None])[0] == 0.0  # what no scan maps is worth nothing


def test_what_a_scan_left_unknown_in_plain_sight_and_near_is_unseeable():
    voxels = VoxelMap(SENSOR, CFG)
    wall = np.array([[x, y, z] for x in (-6.0,) for y in np.arange(-10, 10, 0.2) for z in np.arange(0.1, 2.0, 0.2)])
    voxels.update(wall, SENSOR)
    voxels.mark_unseeable(SENSOR)  # an open sky: nothing came back but from the wall
    assert voxels.unseeable[tuple(voxels.index(np.array([5.0, 0.0, 0.875])))]  # near, in sight
    assert not voxels.unseeable[tuple(voxels.index(np.array([CFG.sure_range + 3.0, 0.0, 0.875])))]  # too far
    assert not voxels.unseeable[tuple(voxels.index(np.array([-8.0, 0.0, 0.875])))]  # behind the wall


def test_the_best_view_looks_into_the_unknown_and_none_is_left_once_all_is_known():
    costmap, voxels = _maps(unknown_beyond_y=10.0)
    view, waypoint = next_best_view(costmap, voxels, np.zeros(3), [], CFG)
    assert view[1] > 10.0  # in the unknown, where it sees most for its travel
    assert np.linalg.norm(waypoint) <= CFG.max_goal_distance + costmap.cell
    costmap, voxels = _maps()
    assert next_best_view(costmap, voxels, np.zeros(3), [], CFG) is None


def test_failed_goals_and_views_taken_are_not_chosen_again():
    costmap, voxels = _maps(unknown_beyond_y=10.0)
    first, _ = next_best_view(costmap, voxels, np.zeros(3), [], CFG)
    avoided, _ = next_best_view(costmap, voxels, np.zeros(3), [np.array([*first, 0.0])], CFG)
    assert np.max(np.abs(avoided - first)) > CFG.blacklist_radius
    other, _ = next_best_view(costmap, voxels, np.zeros(3), [], CFG, taken=[first])
    assert np.max(np.abs(other - first)) > CFG.viewpoint_spacing


def test_a_far_view_is_driven_to_through_a_point_on_its_route():
    costmap, voxels = _maps(unknown_beyond_y=45.0)
    view, waypoint = next_best_view(costmap, voxels, np.zeros(3), [], CFG)
    assert np.linalg.norm(view) > CFG.max_goal_distance
    assert np.linalg.norm(waypoint) <= CFG.max_goal_distance + costmap.cell
    assert waypoint[1] > 0.7 * CFG.max_goal_distance  # along the way, not off to a side


def test_a_next_best_view_mission_explores_the_box_and_ends_when_no_view_is_left(tmp_path):
    from app.mission.config import MissionConfig
    from app.mission.memory import run_in_memory

    mission = MissionConfig(world="box", planner="nbv", budget_s=150.0, profile="fast", results_dir=str(tmp_path))
    record = run_in_memory(mission)
    assert record.progress.complete and record.progress.reason == "no view left worth driving to"
    assert record.metrics.coverage >= 95.0
