import numpy as np

from schemas import HazardPoints, Header, NavGoal, Vector3
from sim_bridge.config import NavSettings
from sim_bridge.height_grid import HeightGrid
from sim_bridge.sim import Simulator
from sim_bridge.worlds import make_world

from .conftest import sim_config, walled_world


def run_goal(sim: Simulator, x: float, y: float, z: float = 0.0, limit_s: float = 120.0):
    statuses = [m for _, m in sim.on_goal(NavGoal(goal_id=7, position=Vector3(x=x, y=y, z=z)))]
    while sim.time < limit_s and sim.nav.goal is not None:
        statuses += [m for t, m in sim.step() if t.path == "nav/status"]
    return statuses


def test_drives_around_a_wall_to_a_goal_behind_it(tmp_path):
    world = make_world("box", 0, size=20.0, interior_wall=True)  # x = 0 wall with a 4 m gap at +y
    sim = Simulator(sim_config(tmp_path), world)
    statuses = run_goal(sim, 5.0, -5.0)
    assert statuses[0].state == "active" and statuses[-1].state == "reached"
    active = [s for s in statuses if s.state == "active" and s.path_length > 0]
    assert max(s.path_length for s in active) > 20  # it learnt the wall and planned the detour via the gap
    st = sim.vehicle.state
    assert np.hypot(st.x - 5, st.y + 5) <= sim.config.nav.goal_tolerance
    assert sim.vehicle.collisions == 0
    remaining = [s.distance_remaining for s in active]
    assert remaining[-1] < remaining[len(remaining) // 2] < max(remaining)


def test_goal_inside_a_closed_room_fails_in_bounded_time(tmp_path):
    sim = Simulator(sim_config(tmp_path), walled_world(rooms=[(2.0, 2.0, 7.0, 7.0)]))
    statuses = run_goal(sim, 4.5, 4.5, limit_s=150.0)
    final = statuses[-1]
    assert final.state == "failed" and final.reason in ("no path", "no progress"), final
    assert sim.time < 150.0
    inside = (2 < sim.vehicle.state.x < 7) and (2 < sim.vehicle.state.y < 7)
    assert not inside  # never teleported in


def test_goal_above_the_robot_is_on_another_level(tmp_path, box):
    sim = Simulator(sim_config(tmp_path), box)
    final = run_goal(sim, -2.0, -5.0, z=3.0)[-1]
    assert (final.state, final.reason) == ("failed", "goal on another level")


def test_cancel_stops_the_goal(tmp_path, box):
    sim = Simulator(sim_config(tmp_path), box)
    sim.on_goal(NavGoal(goal_id=3, position=Vector3(x=5.0, y=5.0)))
    for _ in range(20):
        sim.step()
    out = sim.on_goal(NavGoal(goal_id=3, position=Vector3(x=5.0, y=5.0), cancel=True))
    assert [(m.goal_id, m.state, m.reason) for _, m in out] == [(3, "failed", "cancelled")]
    for _ in range(30):
        sim.step()
    assert sim.vehicle.state.v == 0.0


def test_the_same_goal_again_drives_on_and_another_preempts_it(tmp_path, box):
    """A restarted supervisor announces the goal it had sent: not a new goal, not a failure."""
    sim = Simulator(sim_config(tmp_path), box)
    sim.on_goal(NavGoal(goal_id=3, position=Vector3(x=5.0, y=5.0)))
    for _ in range(20):
        sim.step()
    started = sim.nav.goal.started
    assert sim.on_goal(NavGoal(header=Header(stamp=sim.time), goal_id=3, position=Vector3(x=5.0, y=5.0))) == []
    assert sim.nav.goal.started == started
    out = sim.on_goal(NavGoal(goal_id=4, position=Vector3(x=-5.0, y=5.0)))
    assert [(m.goal_id, m.state, m.reason) for _, m in out] == [(3, "failed", "preempted"), (4, "active", "")]


def test_the_metrics_count_goals_and_those_behind_the_robot(tmp_path, box):
    sim = Simulator(sim_config(tmp_path), box)
    st = sim.vehicle.state
    st.yaw = 0.0
    sim.on_goal(NavGoal(goal_id=1, position=Vector3(x=st.x + 3.0, y=st.y + 1.0)))  # ahead
    sim.on_goal(NavGoal(goal_id=2, position=Vector3(x=st.x - 3.0, y=st.y + 1.0)))  # behind
    sim.on_goal(NavGoal(goal_id=3, position=Vector3(x=st.x - 3.0, y=st.y), kind="look", yaw=np.pi))  # a turn
    m = sim.snapshot()
    assert (m.goals, m.goals_behind) == (3, 1)


def test_geometric_planner_drives_into_mud_and_gets_stuck(tmp_path):
    world = make_world("box", 0, size=20.0, mud=(-2.0, -8.0, 2.0, 8.0))
    sim = Simulator(sim_config(tmp_path), world)
    sim.vehicle.state.yaw = 0.0
    final = run_goal(sim, 6.0, -5.0)[-1]
    assert (final.state, final.reason) == ("failed", "no progress")
    assert sim.vehicle.stuck_events == 1


def test_hazard_cells_from_the_sampler_keep_the_planner_out_of_mud(tmp_path):
    world = make_world("box", 0, size=20.0, mud=(-2.0, -10.0, 2.0, 6.0))  # wall to wall but a 4 m gap at +y
    sim = Simulator(sim_config(tmp_path), world)
    sim.vehicle.state.yaw = 0.0
    xs, ys = np.meshgrid(np.arange(-2.0, 2.0, 0.25) + 0.125, np.arange(-10.0, 6.0, 0.25) + 0.125)
    sim.on_hazards(HazardPoints(points=np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)]), cell=0.25))
    final = run_goal(sim, 6.0, -5.0, limit_s=200.0)[-1]
    assert final.state == "reached" and sim.vehicle.stuck_events == 0
    assert max(row[2] for row in sim.metrics.trajectory) > 6.0  # round the mud's end


def test_hazard_points_off_the_window_or_not_finite_are_ignored(tmp_path, box):
    sim = Simulator(sim_config(tmp_path), box)
    grid = sim.nav.grid
    # The codec refuses these; the simulator, called in-process, still ignores them.
    bad = np.array([[np.nan, 0.0, 0.0], [1e9, 0.0, 0.0], [np.inf, -np.inf, 0.0]])
    sim.on_hazards(HazardPoints.model_construct(header=Header(), points=bad, cell=0.25))
    assert not grid.hazard.any()
    sim.on_hazards(HazardPoints(points=np.array([[2.1, -5.1, 0.0]]), cell=0.25))
    i, j = grid.to_index((2.1, -5.1))
    assert grid.hazard.sum() == round(0.25 / grid.cell) ** 2  # the whole 0.25 m square it stands for
    assert grid.hazard[i, j] and grid.obstacles()[i, j]


def test_a_robot_standing_in_a_hazard_drives_out_of_it(tmp_path):
    world = make_world("box", 0, size=20.0)
    sim = Simulator(sim_config(tmp_path), world)
    st = sim.vehicle.state
    xs, ys = np.meshgrid(np.arange(-3.0, 3.0, 0.25) + st.x, np.arange(-3.0, 3.0, 0.25) + st.y)
    sim.on_hazards(HazardPoints(points=np.column_stack([xs.ravel(), ys.ravel(), np.zeros(xs.size)]), cell=0.25))
    final = run_goal(sim, st.x + 6.0, st.y, limit_s=60.0)[-1]
    assert final.state == "reached"


def test_look_goal_turns_in_place_to_its_heading(tmp_path, box):
    sim = Simulator(sim_config(tmp_path), box)
    start = sim.vehicle.state
    x0, y0, yaw0 = start.x, start.y, start.yaw
    target = float(np.angle(np.exp(1j * (yaw0 + 2.0))))
    statuses = [m for _, m in sim.on_goal(NavGoal(goal_id=4, position=Vector3(x=x0, y=y0), kind="look", yaw=target))]
    while sim.time < 10.0 and sim.nav.goal is not None:
        statuses += [m for t, m in sim.step() if t.path == "nav/status"]
    st = sim.vehicle.state
    assert statuses[-1].state == "reached" and sim.time < 4.0  # 115 degrees at up to 90 deg/s
    assert abs(np.angle(np.exp(1j * (st.yaw - target)))) <= np.deg2rad(5.0)
    assert np.hypot(st.x - x0, st.y - y0) < 0.05


def test_look_goal_without_a_heading_fails_with_a_reason(tmp_path, box):
    sim = Simulator(sim_config(tmp_path), box)
    sim.on_goal(NavGoal(goal_id=5, position=Vector3(x=0.0, y=0.0), kind="look"))
    statuses = [m for t, m in sim.step() if t.path == "nav/status"]
    assert (statuses[-1].state, statuses[-1].reason) == ("failed", "look goal without yaw")


def _grid_with(heights) -> HeightGrid:
    """A 20 m grid whose cells get returns at heights(x, y), one return every 5 cm."""
    grid = HeightGrid(NavSettings(window_m=20.0, cell_m=0.25), 0.3, (0.0, 0.0))  # cells the slope fills
    xs = np.arange(-9.9, 9.9, 0.05)
    x, y = (a.ravel() for a in np.meshgrid(xs, xs))
    grid.add(np.column_stack([x, y, heights(x, y)]), 0.0)
    return grid


def test_a_robot_boxed_in_by_a_slope_the_height_test_calls_obstacles_plans_out_over_it():
    # ground rising at 22° all round a 1 m flat patch: every cell of the slope is "tall" to the height test
    slope = _grid_with(lambda x, y: np.tan(np.radians(22)) * np.maximum(np.hypot(x, y) - 0.5, 0))
    assert slope.obstacles()[slope.to_index((1.5, 0.0))[0], slope.to_index((1.5, 0.0))[1]]
    path = slope.plan((0.0, 0.0), (6.0, 0.0), 0.75)
    assert path is not None and np.hypot(*(path.xy[-1] - (6.0, 0.0))) <= 0.75
    # a 1 m wall round the same patch stays an obstacle: no way out
    walled = _grid_with(lambda x, y: np.where(np.abs(np.hypot(x, y) - 2.0) < 0.2, 1.0, 0.0))
    assert walled.plan((0.0, 0.0), (6.0, 0.0), 0.75) is None


def test_a_goal_off_the_window_is_driven_towards_not_waited_for():
    flat = _grid_with(lambda x, y: np.zeros_like(x))  # a 20 m window of flat ground round the robot
    path = flat.plan((0.0, 0.0), (30.0, 5.0), 0.75)  # 30 m off: beyond the window's edge
    assert path is not None and len(path.cells) > 1
    end = path.xy[-1]
    gap = np.hypot(*(end - (30.0, 5.0)))
    assert gap < np.hypot(30.0, 5.0) - 8.0  # most of the way to the window's edge, 10 m out
    assert abs(path.target_gap - gap) < 0.2
