import numpy as np
import pytest

from schemas import Header, NavStatus, Plan
from services.supervisor.config import SupervisorConfig
from services.supervisor.core import Supervisor
from services.supervisor.errors import ClockWentBack, InvalidInput, StaleStamp, UnknownGoal
from services.supervisor.policy import State


def plan(*points, ids=None):
    pts = np.array(points, dtype=float).reshape(-1, 3)
    ids = np.arange(1, len(pts) + 1) if ids is None else np.asarray(ids)
    return Plan(ids=ids, points=pts, source_stamps=np.zeros(len(pts)))


def status(goal_id, state, stamp, **kw):
    return NavStatus(header=Header(stamp=stamp), goal_id=goal_id, state=state, **kw)


def make(**config):
    sup = Supervisor(SupervisorConfig(**config))
    sup.observe_odom(0.0, np.zeros(3))
    return sup


def drive(sup, start, end, t0, t1, steps=20):
    """Odometry along a straight line from ``start`` to ``end`` between stamps t0 and t1."""
    for f, t in zip(np.linspace(0, 1, steps), np.linspace(t0, t1, steps), strict=True):
        sup.observe_odom(t, np.asarray(start) + f * (np.asarray(end) - np.asarray(start)))


def test_first_plan_sends_its_head_and_later_plans_do_not_interrupt():
    sup = make()
    sup.observe_plan(plan([10, 0, 0], [20, 0, 0]))
    goals = sup.take().goals
    assert [(g.goal_id, g.position.x, g.kind) for g in goals] == [(1, 10.0, "explore")]
    assert sup.mission.state is State.NAVIGATING and sup.mission.target.waypoint_id == 1
    assert sup.mission.active.t_planned == pytest.approx(10.0)  # 10 m at 1 m/s
    sup.observe_plan(plan([5, 5, 0], ids=[9]))
    assert sup.take().goals == [] and sup.mission.target.waypoint_id == 1


def test_goal_within_tau_is_visited_and_the_next_head_is_sent():
    sup = make()
    sup.observe_plan(plan([10, 0, 0], [10, 10, 0]))
    sup.take()
    drive(sup, [0, 0, 0], [9.5, 0, 0], 0.0, 9.5)
    out = sup.take()
    assert [(e.waypoint_id, e.outcome) for e in out.events] == [(1, "visited")]
    assert [(g.goal_id, g.position.y) for g in out.goals] == [(2, 10.0)]  # plan still lists 1: skipped
    assert sup.mission.visited == 1 and sup.mission.state is State.NAVIGATING


def test_nav_reached_status_counts_as_visited():
    sup = make()
    sup.observe_plan(plan([10, 0, 0]))
    sup.take()
    sup.observe_nav_status(status(1, "reached", 4.0))
    assert [(e.waypoint_id, e.outcome) for e in sup.take().events] == [(1, "visited")]
    assert sup.mission.state is State.WAITING


def test_goal_expires_past_150_percent_of_the_estimate_and_becomes_taboo():
    sup = make(taboo_c=1.0, taboo_min_duration_s=30.0)
    sup.observe_plan(plan([20, 0, 0]))
    sup.take()
    drive(sup, [0, 0, 0], [15, 0, 0], 0.0, 30.0)  # estimate 20 s, budget 30 s: not yet expired
    assert sup.mission.state is State.NAVIGATING and sup.take().events == []
    sup.observe_odom(30.1, np.array([15.0, 0.0, 0.0]))
    out = sup.take()
    assert [(e.waypoint_id, e.outcome) for e in out.events] == [(1, "failed")]
    assert [(g.goal_id, g.cancel) for g in out.goals] == [(1, True)]
    assert out.taboo_changed and len(sup.mission.taboo) == 1
    entry = sup.mission.taboo.entries[0]
    assert entry.centre == (20.0, 0.0, 0.0) and entry.half_size == pytest.approx(2.0)
    assert entry.expires == pytest.approx(30.1 + (20.0 - 5.0) ** 2)  # c (t_planned - t'_planned)^2


def test_nav_path_length_replaces_the_euclidean_estimate_and_remaining_distance_sets_t_prime():
    sup = make(taboo_c=0.5)
    sup.observe_plan(plan([10, 0, 0]))
    sup.observe_nav_status(status(1, "active", 0.5, path_length=30.0, distance_remaining=30.0))
    assert sup.mission.active.t_planned == pytest.approx(30.0)
    sup.observe_nav_status(status(1, "active", 44.0, path_length=12.0, distance_remaining=6.0))
    assert sup.mission.active.t_planned == pytest.approx(30.0)  # the planned length is the one at the start
    sup.observe_nav_status(status(1, "active", 45.1))
    assert sup.mission.taboo.entries[0].expires == pytest.approx(45.1 + 0.5 * (30.0 - 6.0) ** 2)


def test_nav_failure_becomes_taboo_with_the_minimum_duration():
    sup = make(taboo_min_duration_s=30.0)
    sup.observe_plan(plan([8, 0, 0]))
    sup.observe_nav_status(status(1, "failed", 2.0))
    out = sup.take()
    assert [e.outcome for e in out.events] == ["failed"]
    assert sup.mission.taboo.entries[0].expires == pytest.approx(32.0)  # (8 - 8)^2 = 0: floored
    sup.observe_odom(31.9, np.zeros(3))
    assert len(sup.mission.taboo) == 1 and not sup.take().taboo_changed
    sup.observe_odom(32.0, np.zeros(3))
    assert len(sup.mission.taboo) == 0 and sup.take().taboo_changed


def test_taboo_can_be_switched_off():
    sup = make(taboo_enabled=False)
    sup.observe_plan(plan([8, 0, 0]))
    sup.observe_nav_status(status(1, "failed", 2.0))
    out = sup.take()
    assert [e.outcome for e in out.events] == ["failed"] and len(sup.mission.taboo) == 0 and not out.taboo_changed


def explored_line(length=30.0):
    """A supervisor that drove from (0,0) to (length,0): relocation nodes every ~2 m along x."""
    sup = make()
    sup.observe_plan(plan([length, 0, 0], ids=[100]))
    drive(sup, [0, 0, 0], [length, 0, 0], 0.0, length, steps=int(length * 2) + 1)
    assert [e.outcome for e in sup.take().events] == ["visited"]
    return sup


def test_relocation_beyond_20_m_drives_the_graph_node_by_node_then_the_goal():
    sup = explored_line()
    now = sup.mission.now
    sup.observe_plan(plan([-1.0, 3.0, 0.0], ids=[101]))  # 31 m away, near the first node
    goals = sup.take().goals
    assert sup.mission.state is State.RELOCATING and sup.mission.relocations == 1
    assert [g.kind for g in goals] == ["relocate"]
    visited_nodes = [goals[0].position.x]
    for _ in range(40):
        if sup.mission.state is not State.RELOCATING:
            break
        sup.observe_plan(plan([5.0, 5.0, 0.0], ids=[102]))  # exploration is paused meanwhile
        now += 2.0
        sup.observe_nav_status(status(sup.mission.active.goal_id, "reached", now))
        visited_nodes += [g.position.x for g in sup.take().goals]
    assert sup.mission.state is State.NAVIGATING and sup.mission.active.kind == "explore" and sup.mission.target.waypoint_id == 101
    assert visited_nodes[-1] == -1.0  # the goal itself, after the nodes
    assert visited_nodes[-2] == pytest.approx(0.0)  # v_g: the node nearest the goal
    assert np.all(np.diff(visited_nodes[:-1]) < 0)  # back along the line


def test_no_relocation_within_20_m():
    sup = explored_line()
    sup.observe_plan(plan([11.0, 0.0, 0.0], ids=[101]))  # 19 m away
    assert sup.mission.state is State.NAVIGATING and [g.kind for g in sup.take().goals] == ["explore"]
    assert sup.mission.relocations == 0


def test_no_relocation_when_start_and_goal_share_the_nearest_node():
    sup = explored_line()
    sup.observe_plan(plan([30.0, 25.0, 0.0], ids=[101]))  # far, but the last node is nearest to both
    assert sup.mission.state is State.NAVIGATING and sup.mission.relocations == 0


def test_relocation_can_be_switched_off():
    sup = explored_line()
    sup.reconfigure(SupervisorConfig(relocation_enabled=False))
    sup.observe_plan(plan([-1.0, 3.0, 0.0], ids=[101]))
    assert sup.mission.state is State.NAVIGATING and sup.mission.relocations == 0


def test_failed_relocation_leg_goes_straight_to_the_goal():
    sup = explored_line()
    sup.observe_plan(plan([-1.0, 3.0, 0.0], ids=[101]))
    sup.observe_nav_status(status(sup.mission.active.goal_id, "failed", sup.mission.now + 1))
    assert sup.mission.state is State.NAVIGATING and sup.mission.active.kind == "explore"
    assert sup.counters["relocations_aborted"] == 1 and sup.mission.failed == 0


def test_completion_after_idle_time_with_an_empty_plan():
    sup = make(completion_idle_s=20.0, revisit_spacing=0.0)
    sup.observe_plan(plan())
    sup.observe_odom(100.0, np.zeros(3))
    assert sup.mission.state is State.STARTING  # the mission has not started: never complete
    sup.observe_plan(plan([3, 0, 0]))
    sup.observe_nav_status(status(1, "reached", 101.0))
    sup.observe_plan(plan())
    assert sup.mission.state is State.WAITING
    sup.observe_odom(120.9, np.zeros(3))
    assert sup.mission.state is State.WAITING and not sup.mission.progress().complete
    sup.observe_odom(121.0, np.zeros(3))
    progress = sup.mission.progress()
    assert progress.complete and progress.state == "complete" and "no valid waypoint" in progress.reason
    sup.observe_plan(plan([0, 6, 0], ids=[7]))  # a new valid waypoint resumes the mission
    assert sup.mission.state is State.NAVIGATING and not sup.mission.progress().complete


def idle_after_a_visit(**config):
    sup = make(**config)
    sup.observe_odom(0.0, np.zeros(3), yaw=0.0)
    sup.observe_plan(plan([3, 0, 0]))
    sup.observe_nav_status(status(1, "reached", 1.0))
    sup.observe_plan(plan())
    return sup


def test_look_around_turns_in_quarters_before_completion():
    sup = idle_after_a_visit(look_around_turns=3, look_around_after_s=2.0, completion_idle_s=20.0, revisit_spacing=0.0)
    t, headings = 1.0, []
    for _ in range(3):
        t += 2.0
        sup.observe_odom(t, np.zeros(3), yaw=sup.mission.heading)
        assert sup.mission.state is State.LOOKING and sup.mission.active.kind == "look"
        assert sup.take().goals[-1].yaw == pytest.approx(sup.mission.active.yaw)
        headings.append(sup.mission.active.yaw)
        t += 1.0
        sup.observe_odom(t, np.zeros(3), yaw=sup.mission.active.yaw)  # the turn is done: the nav reports reached
        sup.observe_nav_status(status(sup.mission.active.goal_id, "reached", t))
        assert sup.mission.state is State.WAITING
    assert np.allclose(np.unwrap(headings), [np.pi / 2, np.pi, 3 * np.pi / 2])
    assert sup.mission.visited == 1 and sup.mission.failed == 0 and len(sup.mission.taboo) == 0  # a look is not a waypoint
    sup.observe_odom(t + 19.9, np.zeros(3), yaw=sup.mission.heading)
    assert sup.mission.state is State.WAITING
    sup.observe_odom(t + 20.0, np.zeros(3), yaw=sup.mission.heading)
    assert sup.mission.state is State.COMPLETE


def test_a_waypoint_seen_while_looking_is_driven_to_after_the_turn():
    sup = idle_after_a_visit(look_around_after_s=2.0)
    sup.observe_odom(3.0, np.zeros(3), yaw=0.0)
    assert sup.mission.state is State.LOOKING
    sup.observe_plan(plan([0, 5, 0], ids=[9]))
    assert sup.mission.state is State.LOOKING  # the turn is not interrupted
    sup.observe_nav_status(status(sup.mission.active.goal_id, "reached", 4.0))
    assert sup.mission.state is State.NAVIGATING and sup.mission.target.waypoint_id == 9 and sup.mission.looks == 0


def test_an_expired_look_is_cancelled_and_counts_as_a_turn():
    sup = idle_after_a_visit(look_around_after_s=2.0, min_traverse_s=4.0)
    sup.observe_odom(3.0, np.zeros(3), yaw=0.0)
    goal_id = sup.mission.active.goal_id
    sup.take()
    sup.observe_odom(9.1, np.zeros(3), yaw=0.0)  # past 150 % of 4 s
    cancel = sup.take().goals[-1]
    assert cancel.cancel and cancel.goal_id == goal_id and sup.mission.looks == 1 and sup.mission.failed == 0


def look_around(sup, t):
    """Play the nav stack through a whole look around; returns the time after it."""
    while sup.mission.state in (State.WAITING, State.LOOKING) and sup.mission.looks < sup.config.look_around_turns:
        t += 2.0
        sup.observe_odom(t, sup.mission.robot, yaw=sup.mission.heading)
        if sup.mission.state is State.LOOKING:
            sup.observe_nav_status(status(sup.mission.active.goal_id, "reached", t + 1.0))
            t += 1.0
    return t


def test_revisit_drives_the_graph_to_the_nearest_place_not_looked_around_from():
    sup = make(revisit_spacing=6.0, look_around_after_s=2.0, node_spacing=2.0, connect_radius=3.5)
    drive(sup, [0, 0, 0], [20, 0, 0], 0.0, 20.0, steps=41)  # graph nodes every ~2 m along x
    sup.observe_odom(20.0, np.array([20.0, 0, 0]), yaw=0.0)
    sup.observe_plan(plan([20.5, 0, 0]))
    sup.observe_nav_status(status(1, "reached", 21.0))
    t = look_around(sup, 21.0)
    assert sup.mission.looked == [(20.0, 0.0, 0.0)] and sup.mission.state is State.WAITING
    sup.observe_odom(t + 2.0, np.array([20.0, 0, 0]), yaw=0.0)
    assert sup.mission.state is State.REVISITING and sup.mission.active.kind == "relocate"
    legs = [sup.mission.active.position] + sup.mission.relocation_path
    nodes = sup.mission.graph.positions[:, 0]
    assert legs[-1][0] == nodes[nodes < 14.0].max()  # the first node farther than 6 m back along the graph
    for leg in legs:
        sup.observe_odom(sup.mission.now + 2.0, np.asarray(leg), yaw=np.pi)
    assert sup.mission.state is State.WAITING and sup.mission.looks == 0 and len(sup.mission.looked) == 2
    assert sup.counters["revisits"] == 1


def test_a_failed_revisit_leg_drops_its_edge_and_marks_the_place_looked_at():
    sup = make(revisit_spacing=6.0, look_around_turns=0, look_around_after_s=2.0)
    drive(sup, [0, 0, 0], [20, 0, 0], 0.0, 20.0, steps=41)
    sup.observe_plan(plan([20.5, 0, 0]))
    sup.observe_nav_status(status(1, "reached", 21.0))
    sup.mission.looked = [(20.0, 0.0, 0.0)]
    sup.observe_odom(23.0, np.array([20.0, 0, 0]))
    assert sup.mission.state is State.REVISITING
    target, edges = (sup.mission.relocation_path or [sup.mission.active.position])[-1], sup.mission.graph.graph.number_of_edges()
    sup.observe_nav_status(status(sup.mission.active.goal_id, "failed", 24.0, reason="no path"))
    assert sup.mission.state is State.WAITING and sup.mission.looked[-1] == target
    assert sup.mission.graph.graph.number_of_edges() == edges - 1 and sup.counters["graph_edges_dropped"] == 1
    assert sup.mission.failed == 0 and len(sup.mission.taboo) == 0  # a revisit is not a waypoint


def test_a_waypoint_seen_while_revisiting_takes_over():
    sup = make(revisit_spacing=6.0, look_around_turns=0, look_around_after_s=2.0)
    drive(sup, [0, 0, 0], [20, 0, 0], 0.0, 20.0, steps=41)
    sup.observe_plan(plan([20.5, 0, 0]))
    sup.observe_nav_status(status(1, "reached", 21.0))
    sup.observe_odom(23.0, np.array([20.0, 0, 0]))
    assert sup.mission.state is State.REVISITING
    sup.observe_plan(plan([18.0, 3.0, 0.0], ids=[5]))
    assert sup.mission.state is State.NAVIGATING and sup.mission.active.kind == "explore" and sup.mission.target.waypoint_id == 5


def test_completion_once_every_traversed_place_was_looked_around_from():
    sup = make(revisit_spacing=6.0, look_around_after_s=2.0, completion_idle_s=20.0)
    drive(sup, [0, 0, 0], [5, 0, 0], 0.0, 5.0, steps=6)  # every node within 6 m of the end
    sup.observe_odom(5.0, np.array([5.0, 0, 0]), yaw=0.0)
    sup.observe_plan(plan([5.5, 0, 0]))
    sup.observe_nav_status(status(1, "reached", 6.0))
    t = look_around(sup, 6.0)
    sup.observe_odom(t + 19.9, np.array([5.0, 0, 0]), yaw=0.0)
    assert sup.mission.state is State.WAITING
    sup.observe_odom(t + 20.0, np.array([5.0, 0, 0]), yaw=0.0)
    assert sup.mission.state is State.COMPLETE


def test_no_look_around_when_switched_off():
    sup = idle_after_a_visit(look_around_turns=0, revisit_spacing=0.0, completion_idle_s=20.0)
    sup.observe_odom(21.0, np.zeros(3), yaw=0.0)
    assert sup.mission.state is State.COMPLETE


def test_explored_updates_are_incremental_with_a_periodic_full_set():
    sup = make(explored_full_period_s=5.0)
    ground = np.array([[1.5, 0.5, -0.2], [2.5, -1.5, -0.2], [8.0, 0.0, -0.2]])
    sup.observe_scan(5.0, ground, None)
    updates = sup.take().explored
    assert [(len(u.voxels), u.full) for u in updates] == [(2, False), (2, True)]
    sup.observe_scan(6.0, ground + [0.0, 0.0, 0.1], None)
    assert sup.take().explored == []
    sup.observe_odom(6.5, np.array([7.0, 0.0, 0.0]))
    sup.observe_scan(7.0, ground, None)
    assert [(u.voxels.tolist(), u.total) for u in sup.take().explored] == [([[8, 0, -1]], 3)]


def test_no_goal_before_the_robot_position_is_known():
    sup = Supervisor(SupervisorConfig())
    sup.observe_plan(plan([10, 0, 0]))
    assert sup.mission.state is State.STARTING and sup.counters["plans_before_odometry"] == 1
    sup.observe_odom(0.5, np.zeros(3))
    sup.observe_plan(plan([10, 0, 0]))
    assert sup.mission.state is State.NAVIGATING


def test_bad_inputs_raise_typed_errors_and_leave_the_state_alone():
    sup = make()
    sup.observe_plan(plan([10, 0, 0]))
    with pytest.raises(InvalidInput):
        sup.observe_odom(1.0, np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(UnknownGoal):
        sup.observe_nav_status(status(99, "reached", 1.0))
    with pytest.raises(InvalidInput):
        sup.observe_plan(Plan(ids=np.arange(2), points=np.zeros((1, 3)), source_stamps=np.zeros(2)))
    # The codec refuses such a plan; the core, called in-process, still holds against one.
    sup.observe_plan(Plan.model_construct(ids=np.array([5, 6]), points=np.array([[np.nan, 0, 0], [4, 0, 0]]),
                                          source_stamps=np.zeros(2)))
    assert sup.counters["plan_points_invalid"] == 1 and [t.waypoint_id for t in sup.mission.plan] == [6]
    with pytest.raises(StaleStamp):
        sup.observe_odom(sup.mission.now - 60.0, np.zeros(3))
    assert sup.mission.state is State.NAVIGATING and sup.mission.active.goal_id == 1 and sup.mission.visited == sup.mission.failed == 0


def test_taboo_regions_are_lifted_once_before_completion_and_a_second_failure_there_stands():
    sup = make(completion_idle_s=20.0, revisit_spacing=0.0, look_around_turns=0, taboo_min_duration_s=1000.0)
    sup.observe_plan(plan([8, 0, 0]))
    sup.observe_nav_status(status(1, "failed", 2.0))  # a taboo region that would outlast the mission
    sup.observe_plan(plan())
    sup.observe_odom(22.0, np.zeros(3))
    assert sup.mission.state is State.WAITING and len(sup.mission.taboo) == 0  # lifted, not complete
    assert sup.counters["taboo_lifted"] == 1 and sup.take().taboo_changed
    sup.observe_plan(plan([8.5, 0, 0], ids=[2]))  # the place is tried again and fails again
    sup.observe_nav_status(status(2, "failed", 23.0))
    sup.observe_plan(plan())
    assert sup.mission.taboo.entries[0].retried and not sup.mission.taboo.liftable()
    sup.observe_odom(43.0, np.zeros(3))
    progress = sup.mission.progress()
    assert progress.complete and progress.taboo_regions == 1 and progress.reason.endswith("and lifting 1 taboo region")


def test_taboo_regions_may_stand_at_completion_by_configuration():
    sup = make(completion_idle_s=20.0, revisit_spacing=0.0, look_around_turns=0, taboo_min_duration_s=1000.0,
               taboo_lift_before_complete=False)
    sup.observe_plan(plan([8, 0, 0]))
    sup.observe_nav_status(status(1, "failed", 2.0))
    sup.observe_plan(plan())
    sup.observe_odom(22.0, np.zeros(3))
    assert sup.mission.progress().complete and len(sup.mission.taboo) == 1


def test_a_goal_that_fails_in_a_doorway_bans_the_doorway_not_the_rooms():
    sup = make(taboo_volume=64.0, taboo_min_side=1.0)
    jambs = np.array([[10.0, y, h] for y in (-0.45, 0.45) for h in (0.5, 1.0)])  # a 0.9 m doorway at x = 10
    floor = np.array([[x, 0.0, 0.0] for x in np.arange(0, 12, 0.5)])  # ground returns do not narrow it
    sup.observe_scan(0.5, np.vstack([jambs, floor]), np.zeros(3))
    sup.observe_plan(plan([10, 0, 0]))
    sup.observe_nav_status(status(1, "failed", 2.0))
    assert sup.mission.taboo.entries[0].half_size == pytest.approx(0.5)  # the side floor: 1 m
    sup.observe_plan(plan([30, 0, 0], ids=[2]))  # in the open, far from every return
    sup.observe_nav_status(status(2, "failed", 3.0))
    assert sup.mission.taboo.entries[1].half_size == pytest.approx(2.0)  # the 4 m cube of 64 m³


def test_returns_the_sensor_did_not_get_do_not_size_a_taboo_cube():
    """NaN x or y beside a finite height (a damaged scan) once made a NaN cube, and its TabooList refused."""
    sup = make(taboo_volume=64.0, taboo_min_side=1.0)
    sup.observe_scan(0.5, np.array([[np.nan, 0.0, 0.5], [10.0, np.inf, 0.8], [10.0, 0.6, 0.7]]), np.zeros(3))
    sup.observe_plan(plan([10, 0, 0]))
    sup.observe_nav_status(status(1, "failed", 2.0))
    assert sup.mission.taboo.entries[0].half_size == pytest.approx(0.6)
    assert sup.mission.taboo.message(sup.mission.now).half_sizes.tolist() == [pytest.approx(0.6)]


def test_stale_stamps_are_dropped_and_only_a_clock_going_on_behind_is_a_new_run():
    sup = make()
    sup.observe_odom(100.0, np.zeros(3))
    for k in range(50):  # replayed messages of a few stamps, with current ones between some
        with pytest.raises(StaleStamp):
            sup.observe_odom([0.4, 3.0, 0.2][k % 3], np.zeros(3))
        if k % 7 == 0:
            sup.observe_odom(100.0 + k / 10, np.zeros(3))
    assert sup.mission.now == 104.9
    for k in range(9):  # a simulator restarted at t = 0: its clock goes on
        with pytest.raises(StaleStamp):
            sup.observe_odom(0.1 * (k + 1), np.zeros(3))
    with pytest.raises(ClockWentBack, match="10 messages in a row"):
        sup.observe_odom(1.1, np.zeros(3))


def test_a_revoked_target_is_given_up_without_taboo_and_the_next_waypoint_sent():
    sup = make()
    sup.observe_plan(plan([10, 0, 0], [0, 10, 0], [0, -10, 0]))
    assert [g.goal_id for g in sup.take().goals] == [1]
    sup.observe_revoked([3])  # not the target: only never offered
    assert sup.mission.state is State.NAVIGATING and sup.take().goals == []
    sup.observe_revoked([1])
    out = sup.take()
    assert [(g.goal_id, g.cancel) for g in out.goals] == [(1, True), (2, False)]
    assert out.goals[1].position.y == 10.0 and out.events == [] and not out.taboo_changed
    assert len(sup.mission.taboo) == 0 and sup.mission.failed == 0 and sup.counters["targets_revoked"] == 1
    sup.observe_nav_status(status(2, "reached", 5.0))
    assert sup.take().goals == [] and sup.mission.state is State.WAITING  # 3 stays revoked


def test_a_revoked_target_ends_its_relocation():
    sup = explored_line()
    sup.observe_plan(plan([-1.0, 3.0, 0.0], ids=[101]))
    sup.take()
    assert sup.mission.state is State.RELOCATING
    sup.observe_revoked([101])
    out = sup.take()
    assert [g.cancel for g in out.goals] == [True] and sup.mission.state is State.WAITING
    assert sup.mission.relocation_path == [] and sup.mission.target is None
