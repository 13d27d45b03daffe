import numpy as np
import pytest

from schemas import (
    ExploredUpdate,
    Header,
    Odometry,
    Pose,
    RevokedWaypoints,
    TabooList,
    ValidatedWaypoints,
    Vector3,
    WaypointEvent,
)
from schemas.keys import EXPLORED, ODOM, PLAN, REVOKED, TABOO, WAYPOINT_EVENTS, WAYPOINTS
from services.planner.config import PlannerConfig
from services.planner.node import PlannerNode
from sge.bus.memory import MemoryHub


class Driver:
    """Plays the validator, odometry and supervisor around one planner on an in-memory hub."""

    def __init__(self, tmp_path, **overrides):
        self.hub = MemoryHub()
        values = dict(state_dir=tmp_path, solution_limit=20, merge_radius=0.5) | overrides
        self.config = PlannerConfig(**values)
        self.node = PlannerNode(self.hub.bus(), self.config)
        self.bus = self.hub.bus()
        self.plans = []
        self.bus.subscribe(PLAN, self.plans.append)

    def restart(self):
        self.node.bus.close()
        self.node = PlannerNode(self.hub.bus(), self.config)
        self.hub.drain()

    def send(self, topic, msg):
        self.bus.publish(topic, msg)
        self.hub.drain()

    def odom(self, t, x, y):
        self.send(ODOM, Odometry(header=Header(stamp=t), pose=Pose.planar(x, y)))

    def waypoints(self, t, points, utility=None):
        points = np.asarray(points, dtype=float)
        utility = np.ones(len(points), dtype=np.float32) if utility is None else utility
        self.send(WAYPOINTS, ValidatedWaypoints(header=Header(stamp=t), points=points, utility=utility))

    def event(self, t, waypoint_id, outcome):
        self.send(WAYPOINT_EVENTS, WaypointEvent(header=Header(stamp=t), waypoint_id=waypoint_id,
                                                 position=Vector3(), outcome=outcome))


def test_plan_carries_ids_points_and_source_stamps(tmp_path):
    d = Driver(tmp_path)
    d.waypoints(1.0, [[10, 0, 0], [2, 0, 0]])
    assert d.plans == []  # no pose yet: nothing to plan from
    d.odom(1.1, 0, 0)
    d.waypoints(2.0, [[5, 0, 0]])
    plan = d.plans[-1]
    assert plan.ids.tolist() == [1, 2, 0]
    np.testing.assert_array_equal(plan.points[:, 0], [2, 5, 10])
    assert plan.source_stamps.tolist() == [1.0, 2.0, 1.0]
    assert plan.cost == pytest.approx(10.0)
    assert plan.header.stamp == 2.0 and plan.solve_ms > 0


def test_resolves_on_removals_and_large_moves_only(tmp_path):
    d = Driver(tmp_path)
    d.odom(0.0, 0, 0)
    d.waypoints(1.0, [[10, 0, 0], [20, 0, 0], [30, 0, 0], [0, 40, 0]])
    count = len(d.plans)
    d.odom(1.5, 1.0, 0)  # under resolve_distance
    assert len(d.plans) == count
    d.odom(2.0, 3.0, 0)
    assert len(d.plans) == count + 1
    d.event(3.0, 0, "visited")
    d.event(3.1, 3, "failed")
    assert d.plans[-1].ids.tolist() == [1, 2]
    assert d.node.counters["removed.visited"] == 1 and d.node.counters["removed.failed"] == 1
    d.event(3.2, 99, "visited")
    assert d.node.counters["dropped.unknown_waypoint"] == 1
    d.send(EXPLORED, ExploredUpdate(header=Header(stamp=4.0), voxel_size=0.5, voxels=np.array([[40, 0, 0]])))
    assert d.plans[-1].ids.tolist() == [2]
    d.send(TABOO, TabooList(header=Header(stamp=5.0), centres=np.array([[30.0, 0, 0]]),
                            half_sizes=np.array([2.0]), expires=np.array([60.0])))
    assert d.plans[-1].ids.tolist() == []  # an empty plan: nothing left to explore
    assert d.node.counters["removed.taboo"] == 1


def test_waypoints_the_validator_revokes_leave_the_plan(tmp_path):
    d = Driver(tmp_path)
    d.odom(0.0, 0, 0)
    d.waypoints(1.0, [[10, 0, 0], [20, 0, 3], [30, 0, 0]])
    count = len(d.plans)
    d.send(REVOKED, RevokedWaypoints(header=Header(stamp=2.0), ids=np.array([1, 7]), points=np.zeros((2, 3)),
                                     reason="off_ground"))
    assert len(d.plans) == count + 1 and d.plans[-1].ids.tolist() == [0, 2]
    assert d.node.counters["removed.revoked"] == 1


def test_bad_batches_are_counted_not_raised(tmp_path):
    d = Driver(tmp_path)
    d.odom(0.0, 0, 0)
    d.waypoints(1.0, [[1, 0, 0], [2, 0, 0]], utility=np.ones(1, dtype=np.float32))
    assert d.node.counters["dropped.malformed_batch"] == 1
    nan = ValidatedWaypoints(header=Header(stamp=1.5), points=np.array([[1.0, 0, 0], [0, 0, 0]]),
                             utility=np.ones(2, np.float32))
    nan.points[1, 0] = np.nan  # what a bit flip could send: the codec drops it
    d.send(WAYPOINTS, nan)
    assert d.node.counters["dropped.decode.validator/waypoints"] == 1 and not d.node.planner.goals


def test_malformed_taboo_list_is_dropped_and_logged_and_the_planner_goes_on(tmp_path, caplog):
    d = Driver(tmp_path)
    d.odom(0.0, 0, 0)
    d.waypoints(1.0, [[10, 0, 0], [20, 0, 0]])
    d.send(TABOO, TabooList(header=Header(stamp=50.0), centres=np.array([[10.0, 0, 0]]),
                            half_sizes=np.array([2.0, 2.0]), expires=np.array([60.0])))
    assert d.node.counters["dropped.malformed_taboo"] == 1 and "taboo list lengths differ" in caplog.text
    assert d.node.planner.now == 1.0 and len(d.node.planner.taboo) == 0  # neither the clock nor the list moved
    d.send(TABOO, TabooList(header=Header(stamp=51.0), centres=np.array([[10.0, 0, 0]]),
                            half_sizes=np.array([2.0]), expires=np.array([60.0])))
    assert d.plans[-1].ids.tolist() == [1] and d.node.counters["removed.taboo"] == 1


@pytest.mark.parametrize("merge_when_full", [True, False])
def test_bound_holds_on_the_bus(tmp_path, merge_when_full):
    d = Driver(tmp_path, max_nodes=12, merge_when_full=merge_when_full)
    d.odom(0.0, 0, 0)
    rng = np.random.default_rng(5)
    for k in range(6):
        d.waypoints(float(k + 1), rng.uniform(-30, 30, (5, 3)))
        assert len(d.plans[-1].ids) <= 12
    counted = d.node.counters["removed.merged_full"], d.node.counters["removed.full"]
    assert counted == ((30 - 12, 0) if merge_when_full else (0, 30 - 12))


def mission_phase_one(d: Driver):
    rng = np.random.default_rng(7)
    d.odom(0.0, 0, 0)
    d.waypoints(1.0, rng.uniform(-40, 40, (8, 3)))
    d.waypoints(2.0, rng.uniform(-40, 40, (8, 3)))
    d.event(2.5, int(d.plans[-1].ids[0]), "visited")
    d.send(EXPLORED, ExploredUpdate(header=Header(stamp=3.0), voxel_size=2.0,
                                    voxels=np.floor(rng.uniform(-20, 20, (300, 3)) / 2).astype(np.int32)))
    d.send(TABOO, TabooList(header=Header(stamp=3.5), centres=np.array([[10.0, 10, 0]]),
                            half_sizes=np.array([8.0]), expires=np.array([100.0])))


def mission_phase_two(d: Driver):
    rng = np.random.default_rng(8)
    d.odom(4.0, 6, 2)
    d.waypoints(5.0, rng.uniform(-40, 40, (8, 3)))
    d.event(5.5, int(d.plans[-1].ids[0]), "failed")


def snapshot(node: PlannerNode) -> dict:
    p = node.planner
    return {
        "goals": [(w.id, w.point.tolist(), w.stamp, w.utility) for w in p.goals.waypoints()],
        "next_id": p.goals.next_id,
        "explored": (p.explored.voxel_size, p.explored.keys().tolist()),
        "taboo": (p.taboo.centres.tolist(), p.taboo.half_sizes.tolist(), p.taboo.expires.tolist()),
        "order": p.order, "robot": p.robot.tolist(), "home": p.home.tolist(), "now": p.now,
    }


def plan_content(plan):
    return plan.ids.tolist(), plan.points.tolist(), plan.source_stamps.tolist(), plan.cost


def test_restarted_planner_resumes_the_same_mission(tmp_path):
    steady = Driver(tmp_path / "steady")
    mission_phase_one(steady)
    before = snapshot(steady.node)
    assert before["explored"][1] and before["goals"]

    restarted = Driver(tmp_path / "restarted")
    mission_phase_one(restarted)
    restarted.restart()
    assert snapshot(restarted.node) == before
    assert restarted.node.counters["state_restored"] == 1
    assert plan_content(restarted.plans[-1]) == plan_content(steady.plans[-1])  # republished at start

    mission_phase_two(steady)
    mission_phase_two(restarted)
    assert snapshot(restarted.node) == snapshot(steady.node)
    assert plan_content(restarted.plans[-1]) == plan_content(steady.plans[-1])
    assert restarted.plans[-1].header.seq == steady.plans[-1].header.seq


def test_unreadable_state_starts_empty(tmp_path):
    (tmp_path / "planner.npz").write_bytes(b"not a state file")
    d = Driver(tmp_path)
    assert d.node.counters["state_rejected.malformed"] == 1 and len(d.node.planner.goals) == 0
    d.odom(0.0, 0, 0)
    d.waypoints(1.0, [[3, 0, 0]])
    assert d.plans[-1].ids.tolist() == [0]
    assert not (tmp_path / "planner.npz.tmp").exists()


def test_lowering_the_bound_at_run_time_drops_and_replans(tmp_path):
    from schemas import ConfigUpdate
    from schemas.keys import CONFIG

    d = Driver(tmp_path)
    d.odom(0.0, 0, 0)
    d.waypoints(1.0, [[k * 3.0, 0, 0] for k in range(1, 7)])
    head = int(d.plans[-1].ids[0])
    d.bus.publish(CONFIG, ConfigUpdate(service="planner", values={"max_nodes": 3}), service="planner")
    d.hub.drain()
    assert d.node.counters["config_applied"] == 1
    assert len(d.plans[-1].ids) == 3 and head in d.plans[-1].ids.tolist()


def test_batch_publishes_the_insertion_plan_first_then_the_searched_one(tmp_path):
    d = Driver(tmp_path)
    d.odom(0.0, 0, 0)
    rng = np.random.default_rng(11)
    d.waypoints(1.0, rng.uniform(-40, 40, (20, 3)))
    before = len(d.plans)
    d.waypoints(2.0, rng.uniform(-40, 40, (6, 3)))
    first, final = d.plans[before], d.plans[-1]
    new_ids = set(range(20, 26)) & set(w.id for w in d.node.planner.goals.waypoints())
    assert new_ids and new_ids <= set(first.ids.tolist())  # the new waypoints are in the very first plan
    assert sorted(first.ids.tolist()) == sorted(final.ids.tolist())
    assert final.cost <= first.cost
    assert final.header.seq == first.header.seq + (len(d.plans) - before - 1)
    assert d.node.counters["insertion_plans"] == 2
    assert d.node.planner.order == final.ids.tolist()
