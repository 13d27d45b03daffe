import numpy as np
from validator_scenes import flat, with_box

from schemas import (
    ConfigUpdate,
    ExploredUpdate,
    Header,
    Odometry,
    Plan,
    PointCloud,
    Pose,
    TabooList,
    WaypointCandidates,
)
from schemas.keys import CANDIDATES, CONFIG, EXPLORED, ODOM, PLAN, REGISTERED_SCAN, REVOKED, TABOO, WAYPOINTS
from services.validator.config import ValidatorConfig
from services.validator.node import ValidatorNode
from sge.bus import MemoryHub


def candidates(points, stamp):
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    return WaypointCandidates(
        header=Header(stamp=stamp),
        points=pts,
        utility=np.ones(len(pts), dtype=np.float32),
        pixels=np.zeros((len(pts), 2), dtype=np.int32),
    )


def taboo_at(centre, expires):
    return TabooList(centres=np.array([centre], float), half_sizes=np.array([2.0]), expires=np.array([expires]))


class Harness:
    def __init__(self, config=None, before=None):
        self.hub = MemoryHub()
        self.io = self.hub.bus()
        if before is not None:
            before(self.io)
        self.node = ValidatorNode(self.hub.bus(), config or ValidatorConfig())
        self.out = []
        self.io.subscribe(WAYPOINTS, self.out.append)

    def send(self, topic, msg):
        self.io.publish(topic, msg)
        self.hub.drain()


def test_node_validates_candidates_against_scans_taboo_and_explored():
    h = Harness()
    h.send(ODOM, Odometry(header=Header(stamp=1.0), pose=Pose.planar(0.0, 0.0)))
    scene = with_box(flat(extent=8.0), 4.0, 0.0, 1.5, 0.5).astype(np.float32)
    h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=1.0), xyz=scene))
    h.send(TABOO, taboo_at([0.0, 5.0, 0.0], expires=10.0))
    h.send(EXPLORED, ExploredUpdate(voxel_size=1.0, voxels=np.array([[-3, 0, 0]], dtype=np.int32), full=True))
    points = [[1.0, -2.0, 0.0], [4.0, 0.0, 0.5], [0.0, 5.0, 0.0], [-2.5, 0.5, 0.0]]
    h.send(CANDIDATES, candidates(points, stamp=2.0))
    h.send(CANDIDATES, candidates(points, stamp=11.0))  # the taboo cube has expired by then
    first, second = h.out
    assert first.header.stamp == 2.0
    assert first.points.tolist() == [[1.0, -2.0, 0.0]]
    assert first.rejected == {"obstacle": 1, "taboo": 1, "explored": 1}
    assert second.points.tolist() == [[1.0, -2.0, 0.0], [0.0, 5.0, 0.0]]
    assert second.rejected == {"obstacle": 1, "explored": 1}
    assert h.node.counters["rejected.taboo"] == 1 and h.node.counters["accepted"] == 3


def test_every_batch_is_published_even_when_empty():
    h = Harness(ValidatorConfig(boundary={"box": (-1, -1, -1, 1, 1, 1)}))
    h.send(CANDIDATES, candidates([[5.0, 0.0, 0.0], [6.0, 0.0, 0.0]], stamp=3.0))
    h.send(CANDIDATES, candidates(np.zeros((0, 3)), stamp=4.0))
    assert [(m.header.stamp, len(m.points), m.rejected) for m in h.out] == [(3.0, 0, {"boundary": 2}), (4.0, 0, {})]


def test_bad_inputs_are_counted_not_raised():
    h = Harness()
    h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=1.0), xyz=flat(extent=2.0).astype(np.float32)))
    bad = candidates([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]], 2.0).model_copy(update={"utility": np.ones(1, np.float32)})
    h.send(CANDIDATES, bad)
    nan = candidates([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 3.0)
    nan.points[0, 0] = np.nan  # what a bit flip could send: the codec drops it
    h.send(CANDIDATES, nan)
    h.send(TABOO, TabooList(centres=np.zeros((1, 3)), half_sizes=np.zeros(2), expires=np.zeros(1)))
    assert h.node.counters["dropped.no_robot_pose"] == 1
    assert h.node.counters["dropped.malformed_candidates"] == 1
    assert h.node.counters["dropped.decode.sampler/candidates"] == 1
    assert h.node.counters["dropped.malformed_taboo"] == 1
    assert [m.rejected for m in h.out] == [{"malformed_candidates": 2}]


def test_node_asks_for_the_taboo_list_and_explored_set_on_start():
    def supervisor_state(bus):
        bus.serve(TABOO, lambda: taboo_at([0.0, 0.0, 0.0], expires=100.0))
        bus.serve(EXPLORED, lambda: ExploredUpdate(voxel_size=1.0, voxels=np.array([[5, 5, 0]], np.int32), full=True))

    h = Harness(before=supervisor_state)
    h.send(CANDIDATES, candidates([[0.0, 0.0, 0.0], [5.5, 5.5, 0.0], [10.0, 0.0, 0.0]], stamp=1.0))
    assert h.out[0].rejected == {"taboo": 1, "explored": 1}


def test_config_update_over_the_bus_changes_the_boundary():
    h = Harness()
    update = ConfigUpdate(service="validator", values={"boundary": {"box": [0, 0, -1, 1, 1, 1]}})
    h.io.publish(CONFIG, update, service="validator")
    h.send(CANDIDATES, candidates([[5.0, 0.0, 0.0]], stamp=1.0))
    assert h.out[0].rejected == {"boundary": 1}


RECHECK = ValidatorConfig(recheck_plan=True)


def plan_of(points, ids, stamp=0.0):
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    return Plan(header=Header(stamp=stamp), ids=np.asarray(ids, dtype=np.int64), points=pts,
                source_stamps=np.zeros(len(pts)))


def test_planned_waypoints_later_scans_place_off_the_ground_are_revoked_once():
    h = Harness(RECHECK)
    revoked = []
    h.io.subscribe(REVOKED, revoked.append)
    h.send(ODOM, Odometry(header=Header(stamp=1.0), pose=Pose.planar(0.0, 0.0)))
    h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=1.0), xyz=flat(extent=8.0).astype(np.float32)))
    # beyond the 40 m window: seen by the camera only, accepted; one 3 m up (a tree's crown), one 0.5 m
    # (a bush's top: not where a goal should be, but reached all the same), one on the ground under a
    # crown that the scans will show without the ground beneath it
    far = [[30.0, 0.0, 3.0], [30.0, 4.0, 0.5], [30.0, -14.0, 0.0]]
    h.send(CANDIDATES, candidates(far, stamp=1.5))
    assert len(h.out[-1].points) == 3
    h.send(PLAN, plan_of(far, ids=[5, 6, 7]))
    assert revoked == []
    h.send(ODOM, Odometry(header=Header(stamp=2.0), pose=Pose.planar(14.0, 0.0)))
    crown = flat(extent=1.0, z=3.0, centre=(30.0, 0.0))  # over the ground there: an obstacle cell too
    lone_crown = flat(extent=1.0, z=3.0, centre=(30.0, -14.0))  # 8 m from the nearest ground seen
    scan = np.vstack([flat(extent=8.0, centre=(28.0, 2.0)), crown, lone_crown]).astype(np.float32)
    h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=2.0), xyz=scan))
    assert h.node.core.traversability.classify(np.array(far)).tolist() == ["obstacle", "off_ground", "off_ground"]
    assert [(m.ids.tolist(), m.points.tolist(), m.reason) for m in revoked] == [([5], [far[0]], "off_ground")]
    h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=3.5), xyz=scan))
    assert len(revoked) == 1 and h.node.counters["revoked.off_ground"] == 1  # once: the planner drops it


def test_the_plan_is_checked_again_no_more_often_than_its_period_and_not_when_off():
    cases = [(RECHECK, [[1], [2]]), (ValidatorConfig(recheck_plan=True, recheck_period_s=5.0), [[1, 2]]),
             (ValidatorConfig(recheck_plan=False), [])]
    for config, expected in cases:
        h = Harness(config)
        revoked = []
        h.io.subscribe(REVOKED, revoked.append)
        h.send(ODOM, Odometry(header=Header(stamp=1.0), pose=Pose.planar(0.0, 0.0)))
        scan = flat(extent=8.0).astype(np.float32)
        h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=1.0), xyz=scan))
        h.send(PLAN, plan_of([[2.0, 0.0, 1.2]], ids=[1]))
        h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=2.0), xyz=scan))  # within the period
        h.send(PLAN, plan_of([[2.0, 0.0, 1.2], [3.0, 0.0, 1.2]], ids=[1, 2]))
        h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=7.0), xyz=scan))
        assert [m.ids.tolist() for m in revoked] == expected, config


def test_a_malformed_plan_is_dropped_and_counted():
    h = Harness(RECHECK)
    revoked = []
    h.io.subscribe(REVOKED, revoked.append)
    h.send(ODOM, Odometry(header=Header(stamp=1.0), pose=Pose.planar(0.0, 0.0)))
    h.send(PLAN, plan_of([[2.0, 0.0, 1.2]], ids=[1]))
    h.send(PLAN, Plan(ids=np.array([1, 2]), points=np.zeros((1, 3)), source_stamps=np.zeros(2)))
    assert h.node.counters["dropped.malformed_plan"] == 1
    h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=1.0), xyz=flat(extent=4.0).astype(np.float32)))
    assert [m.ids.tolist() for m in revoked] == [[1]]  # the last good plan stands


def test_a_restarted_validator_asks_the_planner_for_its_plan():
    h = Harness(RECHECK, before=lambda io: io.serve(PLAN, lambda: plan_of([[2.0, 0.0, 1.2]], ids=[4])))
    revoked = []
    h.io.subscribe(REVOKED, revoked.append)
    h.send(ODOM, Odometry(header=Header(stamp=1.0), pose=Pose.planar(0.0, 0.0)))
    h.send(REGISTERED_SCAN, PointCloud(header=Header(stamp=1.0), xyz=flat(extent=4.0).astype(np.float32)))
    assert [m.ids.tolist() for m in revoked] == [[4]]
