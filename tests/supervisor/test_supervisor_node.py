import json
import logging

import numpy as np

from schemas import Header, NavStatus, Odometry, Plan, PointCloud, Pose, Quaternion, Vector3
from schemas.keys import (
    EXPLORED,
    NAV_GOAL,
    NAV_STATUS,
    ODOM,
    PLAN,
    PROGRESS,
    REGISTERED_SCAN,
    RELOCATION_GRAPH,
    TABOO,
    WAYPOINT_EVENTS,
)
from services.supervisor.config import SupervisorConfig
from services.supervisor.node import SupervisorNode
from services.supervisor.persistence import state_path
from services.supervisor.snapshot import to_state
from sge.bus import MemoryHub

OUTPUTS = {
    "goals": NAV_GOAL,
    "events": WAYPOINT_EVENTS,
    "taboo": TABOO,
    "explored": EXPLORED,
    "graph": RELOCATION_GRAPH,
    "progress": PROGRESS,
}


class Harness:
    """The supervisor on an in-memory bus; the test plays odometry, planner and navigation stack."""

    def __init__(self, hub=None, **config):
        self.hub = hub or MemoryHub()
        self.io = self.hub.bus()
        self.got = {name: [] for name in OUTPUTS}
        for name, topic in OUTPUTS.items():
            self.io.subscribe(topic, self.got[name].append)
        self.start(**config)

    def start(self, **config):
        self.config = SupervisorConfig(**config)
        self.bus = self.hub.bus()
        self.node = SupervisorNode(self.bus, self.config)
        self.hub.drain()

    def send(self, topic, msg):
        self.io.publish(topic, msg)
        self.hub.drain()

    def odom(self, t, x, y=0.0):
        self.send(ODOM, Odometry(header=Header(stamp=t), pose=Pose.planar(x, y)))

    def plan(self, *points, ids):
        pts = np.array(points, dtype=float).reshape(-1, 3)
        self.send(PLAN, Plan(ids=np.asarray(ids), points=pts, source_stamps=np.zeros(len(pts))))

    def status(self, goal_id, state, t, **kw):
        self.send(NAV_STATUS, NavStatus(header=Header(stamp=t), goal_id=goal_id, state=state, **kw))

    def scan(self, t, points):
        self.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=t), xyz=np.asarray(points, dtype=np.float32)))


def test_node_drives_goals_reports_events_taboo_explored_graph_and_progress():
    h = Harness()
    assert h.got["taboo"][-1].centres.shape == (0, 3)  # announced on start for late joiners
    h.odom(0.0, 0.0)
    h.plan([10, 0, 0], [30, 0, 0], ids=[1, 2])
    assert [(g.goal_id, g.position.x) for g in h.got["goals"]] == [(1, 10.0)]
    for t in range(1, 10):
        h.odom(float(t), float(t))
        h.scan(float(t), [[t + 0.5, 0.5, -0.2], [t + 2.5, 0.5, -0.2]])
    h.status(1, "reached", 9.5)
    assert [(e.waypoint_id, e.outcome) for e in h.got["events"]] == [(1, "visited")]
    assert [(g.goal_id, g.position.x) for g in h.got["goals"]] == [(1, 10.0), (2, 30.0)]
    h.odom(40.0, 9.0)  # 30.5 s after the goal was sent, 21 m estimate: not yet 150 %
    assert len(h.got["events"]) == 1
    h.odom(41.1, 9.0)
    assert [e.outcome for e in h.got["events"]] == ["visited", "failed"]
    assert h.got["goals"][-1].cancel and h.got["goals"][-1].goal_id == 2
    assert h.got["taboo"][-1].centres.tolist() == [[30.0, 0.0, 0.0]]
    assert h.got["explored"][-1].total == len(h.node.mission.explored) > 8
    assert len(h.got["graph"][-1].nodes) == len(h.node.mission.graph) >= 4
    last = h.got["progress"][-1]
    assert (last.state, last.visited, last.failed, last.taboo_regions) == ("waiting", 1, 1, 1)


def test_progress_is_published_at_1_hz_of_message_time_without_changes():
    h = Harness()
    h.odom(0.0, 0.0)
    before = len(h.got["progress"])
    for t in np.arange(0.1, 3.05, 0.1):
        h.odom(float(t), 0.0)
    stamps = [p.header.stamp for p in h.got["progress"][before:]]
    assert len(stamps) == 3 and np.allclose(np.diff(stamps), 1.0)


def test_completion_is_reported_on_progress():
    h = Harness(completion_idle_s=20.0, look_around_turns=0, revisit_spacing=0.0)
    h.odom(0.0, 0.0)
    h.plan([2, 0, 0], ids=[1])
    h.status(1, "reached", 1.0)
    h.plan(ids=[])
    h.odom(21.0, 0.0)
    assert h.got["progress"][-1].complete and h.got["progress"][-1].state == "complete"


def test_look_around_goals_carry_the_heading_from_odometry():
    h = Harness(look_around_after_s=2.0, look_around_turns=3)
    h.send(ODOM, Odometry(header=Header(stamp=0.0), pose=Pose.planar(0.0, 0.0, yaw=0.5)))
    h.plan([2, 0, 0], ids=[1])
    h.status(1, "reached", 1.0)
    h.plan(ids=[])
    h.send(ODOM, Odometry(header=Header(stamp=3.5), pose=Pose.planar(2.0, 0.0, yaw=0.5)))
    look = h.got["goals"][-1]
    assert look.kind == "look" and np.isclose(look.yaw, 0.5 + np.pi / 2) and look.position.x == 2.0
    assert h.got["progress"][-1].state == "looking"


def test_bad_inputs_are_logged_and_counted():
    h = Harness()
    h.odom(0.0, 0.0)
    nan = Pose.model_construct(position=Vector3.model_construct(x=float("nan"), y=0.0, z=0.0), orientation=Quaternion())
    h.send(ODOM, Odometry.model_construct(header=Header(stamp=1.0), pose=nan))  # what a bit flip could send
    h.plan(ids=[])
    h.status(42, "reached", 1.0)
    h.plan([5, 0, 0], ids=[1])
    h.status(1, "failed", 1.5)  # goal 1 failed; then its stale statuses keep coming
    h.status(1, "failed", 1.6)
    h.plan(ids=[])
    h.status(-1, "idle", 1.0)
    h.scan(1.0, [[np.nan, 0.0, 0.0]])
    h.send(PLAN, Plan(ids=np.arange(3), points=np.zeros((1, 3)), source_stamps=np.zeros(1)))
    c = h.node.counters
    assert c["dropped.decode.odometry/odom"] == 1  # the codec refuses a NaN pose
    assert c["dropped.nav_status.unknown_goal"] == 1
    assert c["dropped.plan.invalid_input"] == 1
    assert c["dropped.nav_status.stale_goal"] == 1
    assert c["nav_status_without_goal"] == 1 and c["plans_empty"] == 2
    h.plan([0, 5, 0], ids=[2])  # still working
    assert [(g.goal_id, g.cancel) for g in h.got["goals"]] == [(1, False), (1, True), (2, False)]


def test_repeated_failures_log_their_1st_and_10th_time_and_stale_goals_only_at_debug(caplog):
    h = Harness()
    h.odom(0.0, 0.0)
    h.plan([5, 0, 0], ids=[1])
    h.status(1, "failed", 0.5)
    with caplog.at_level(logging.DEBUG, logger="sge.supervisor"):
        for k in range(12):
            h.send(PLAN, Plan(ids=np.arange(3), points=np.zeros((1, 3)), source_stamps=np.zeros(1)))
            h.status(1, "failed", 1.0 + k)
    assert h.node.counters["dropped.plan.invalid_input"] == h.node.counters["dropped.nav_status.stale_goal"] == 12
    logged = [(r.levelno, r.getMessage().split(":")[0]) for r in caplog.records if "dropped" in r.getMessage()]
    assert logged == [(logging.WARNING, "dropped plan"), (logging.DEBUG, "dropped nav_status")] * 2


def test_clock_going_back_starts_a_new_mission():
    h = Harness()
    h.odom(100.0, 0.0)
    h.plan([5, 0, 0], ids=[1])
    h.odom(0.0, 0.0)  # the simulator restarted, or a message replayed: dropped
    assert h.node.counters["dropped.odom.stale_stamp"] == 1 and h.node.mission.goal_counter == 1
    for k in range(1, 11):  # its clock goes on: a new mission
        h.odom(0.1 * k, 0.0)
    assert h.node.counters["missions_reset"] == 1
    assert h.node.mission.goal_counter == 0 and h.node.mission.now == 1.0


def run_mission_until_restart(h):
    """Visit one goal, fail one (taboo), start a relocation, with scans building the explored set."""
    h.odom(0.0, 0.0)
    h.plan([30, 0, 0], ids=[1])
    for t in range(1, 31):
        h.odom(float(t), float(t))
        h.scan(float(t), [[t + 1.0, 0.5, -0.2], [t - 1.0, -0.5, -0.2]])
    h.plan([28, 4, 0], ids=[2])
    h.status(2, "failed", 31.0)
    h.plan([-2, 2, 0], [40, 0, 0], ids=[3, 4])
    assert h.node.mission.state == "relocating"
    h.status(h.node.mission.active.goal_id, "reached", 33.0)
    h.odom(34.5, 28.0)  # a last message more than persist_period_s later flushes throttled state


def test_restarted_supervisor_resumes_with_identical_state(tmp_path):
    h = Harness(state_dir=tmp_path)
    run_mission_until_restart(h)
    before = to_state(h.node.mission)
    assert before["visited"] == 1 and before["failed"] == 1 and len(before["taboo"]["entries"]) == 1
    assert json.loads(state_path(tmp_path).read_text())["goal_counter"] == before["goal_counter"]
    active = h.node.mission.active.goal_id
    h.bus.close()  # killed: its subscriptions vanish
    goals_before = len(h.got["goals"])
    h.start(state_dir=tmp_path)
    assert to_state(h.node.mission) == before
    resent = h.got["goals"][goals_before:]
    assert [(g.goal_id, g.kind) for g in resent] == [(active, "relocate")]  # the nav stack gets it again
    assert h.got["taboo"][-1].centres.tolist() == [[28.0, 4.0, 0.0]]
    assert h.got["explored"][-1].full and h.got["explored"][-1].total == len(before["explored"]["voxels"])
    # ... and continues the same mission: the next relocation node, with the next goal id.
    h.status(active, "reached", 35.0)
    assert h.got["goals"][-1].goal_id == active + 1
    assert h.node.counters["state_restored"] == 1


def test_corrupt_state_starts_a_new_mission(tmp_path):
    state_path(tmp_path).write_text("{not json")
    h = Harness(state_dir=tmp_path)
    assert h.node.counters["state_rejected.malformed"] == 1 and h.node.mission.goal_counter == 0
    h.odom(0.0, 0.0)
    h.plan([5, 0, 0], ids=[1])
    assert json.loads(state_path(tmp_path).read_text())["goal_counter"] == 1


def test_a_clean_stop_writes_the_latest_state(tmp_path):
    h = Harness(state_dir=tmp_path, persist_period_s=60.0)
    h.odom(0.0, 0.0)
    for t in range(1, 5):
        h.scan(float(t), [[t + 0.5, 0.5, -0.2]])
    assert len(json.loads(state_path(tmp_path).read_text())["explored"]["voxels"]) < 4  # throttled
    h.node.close()
    saved = json.loads(state_path(tmp_path).read_text())
    saved.pop("version")
    assert saved == json.loads(json.dumps(to_state(h.node.mission)))


def test_a_killed_supervisor_loses_no_explored_voxel_the_state_file_had_not_saved(tmp_path):
    h = Harness(state_dir=tmp_path, persist_period_s=1000.0)  # the periodic file: never, in this test
    h.odom(0.0, 0.0)
    h.plan([30, 0, 0], ids=[1])  # a decision: written at once
    for t in range(1, 11):
        h.odom(float(t), float(t))
        h.scan(float(t), [[t + 1.0, 0.5, -0.2], [t - 1.0, -0.5, -0.2]])
    explored = set(h.node.mission.explored.keys)
    saved = json.loads(state_path(tmp_path).read_text())["explored"]["voxels"]
    assert len(saved) < len(explored)  # the file lags what was explored
    h.bus.close()  # killed: no last save
    h.start(state_dir=tmp_path, persist_period_s=1000.0)
    assert set(h.node.mission.explored.keys) == explored
    assert h.got["explored"][-1].full and h.got["explored"][-1].total == len(explored)


def test_a_torn_journal_keeps_its_whole_records_and_a_new_mission_clears_it(tmp_path):
    from services.supervisor.persistence import ExploredJournal

    journal = ExploredJournal(tmp_path)
    journal.append(np.array([[1, 2, 3], [4, 5, 6]], dtype=np.int32))
    journal.close()
    with open(journal.path, "ab") as f:
        f.write(b"\x01\x02\x03\x04\x05")  # cut short by a kill
    assert journal.read().tolist() == [[1, 2, 3], [4, 5, 6]]
    Harness(state_dir=tmp_path)  # no state file: a new mission
    assert not journal.path.exists()


def test_a_resumed_supervisor_takes_the_planners_current_plan_not_its_saved_one(tmp_path):
    h = Harness(state_dir=tmp_path, persist_period_s=1000.0)
    h.odom(0.0, 0.0)
    h.plan([30, 0, 0], [40, 0, 0], ids=[1, 2])  # goal 1 sent: a decision, written with this plan
    current = Plan(ids=np.array([1, 3]), points=np.array([[30.0, 0, 0], [50.0, 0, 0]]), source_stamps=np.zeros(2))
    h.send(PLAN, current)  # a new plan, the same goal: not written yet
    assert json.loads(state_path(tmp_path).read_text())["plan"][1]["waypoint_id"] == 2
    h.io.serve(PLAN, lambda: current)  # what the planner answers
    h.bus.close()  # killed
    h.start(state_dir=tmp_path, persist_period_s=1000.0)
    assert [t.waypoint_id for t in h.node.mission.plan] == [1, 3]
