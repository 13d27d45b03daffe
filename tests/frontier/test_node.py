"""The geometric baselines' node on an in-memory hub: a scan in, a goal out, by its strategy."""

import numpy as np
import pytest

from schemas import Header, NavGoal, NavStatus, Odometry, PointCloud, Pose
from schemas.keys import NAV_GOAL, NAV_STATUS, ODOM, REGISTERED_SCAN
from services.frontier.config import FrontierConfig
from services.frontier.node import FrontierNode
from sge.bus.memory import MemoryHub


def _ground_and_a_wall() -> np.ndarray:
    """Returns of a LiDAR at 0.75 m: flat ground around it out to 8 m, a wall at x = 6 m."""
    r, a = np.meshgrid(np.arange(1.0, 8.0, 0.25), np.linspace(-np.pi, np.pi, 120, endpoint=False))
    ground = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(r)], -1).reshape(-1, 3)
    y, z = np.meshgrid(np.arange(-4.0, 4.0, 0.2), np.arange(0.1, 1.4, 0.2))
    wall = np.stack([np.full_like(y, 6.0), y, z], -1).reshape(-1, 3)
    return np.concatenate([ground[ground[:, 0] < 6.0], wall]).astype(np.float32)


@pytest.mark.parametrize("strategy", ["nearest", "next_best_view"])
def test_a_scan_gives_a_goal_into_the_unknown_and_a_failed_one_is_not_given_again(strategy):
    hub = MemoryHub()
    node = FrontierNode(hub.bus(), FrontierConfig(strategy=strategy))
    bus = hub.bus()
    goals: list[NavGoal] = []
    bus.subscribe(NAV_GOAL, goals.append)
    bus.publish(ODOM, Odometry(header=Header(stamp=1.0), pose=Pose.planar(0.0, 0.0)))
    scan = PointCloud(header=Header(stamp=1.0), xyz=_ground_and_a_wall(), sensor_pose=Pose.planar(0.0, 0.0, 0.75))
    bus.publish(REGISTERED_SCAN, scan)
    hub.drain()
    assert len(goals) == 1 and not goals[0].cancel
    first = goals[0].position.array()
    assert first[0] < 6.0  # not behind the wall
    bus.publish(NAV_STATUS, NavStatus(header=Header(stamp=2.0), goal_id=goals[0].goal_id, state="failed", reason="no path"))
    bus.publish(REGISTERED_SCAN, scan.model_copy(update={"header": Header(stamp=2.0)}))
    hub.drain()
    assert goals[1].cancel and goals[2].goal_id == goals[0].goal_id + 1
    assert np.linalg.norm(goals[2].position.array()[:2] - first[:2]) > node.config.blacklist_radius


def test_an_empty_scan_is_taken_and_the_node_goes_on():
    hub = MemoryHub()
    node = FrontierNode(hub.bus(), FrontierConfig(strategy="next_best_view"))
    bus = hub.bus()
    bus.publish(ODOM, Odometry(header=Header(stamp=1.0), pose=Pose.planar(0.0, 0.0)))
    bus.publish(REGISTERED_SCAN, PointCloud(header=Header(stamp=1.0), xyz=np.zeros((0, 3), np.float32),
                                            sensor_pose=Pose.planar(0.0, 0.0, 0.75)))
    hub.drain()
    assert node.goal is None and not node.progress.complete  # nothing known yet: no goal, not done either
