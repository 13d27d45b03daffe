"""SimNode on the in-memory bus: topics, stamps, and the same seed giving the same run."""

import numpy as np

from schemas import NavGoal, Vector3
from schemas.keys import (
    CAMERA_INFO,
    CLOCK,
    DEPTH,
    LABELS_GT,
    LIDAR,
    METRICS,
    NAV_GOAL,
    NAV_STATUS,
    POSE_GT,
    RGB,
)
from sge.bus import MemoryHub
from sim_bridge.node import SimNode
from sim_bridge.worlds import make_world

from .conftest import sim_config

GOALS = [(5.0, -5.0), (5.0, 5.0), (-5.0, 5.0)]
TOPICS = (RGB, DEPTH, CAMERA_INFO, LABELS_GT, LIDAR, POSE_GT, CLOCK, METRICS, NAV_STATUS)


def run(tmp_path, seed: int, seconds: float = 25.0):
    """A scripted goal publisher: the next goal whenever the last one ends."""
    hub = MemoryHub()
    config = sim_config(tmp_path, seed=seed, camera_enabled=True, max_sim_time=seconds,
                        camera={"width": 64, "height": 48})
    node = SimNode(hub.bus(), config, make_world("box", 0, size=20.0, interior_wall=True))
    script = hub.bus()
    log: list[tuple[str, float]] = []
    statuses, lidar, poses = [], [], []

    def send_next():
        if len(statuses) == 0 or statuses[-1].state in ("reached", "failed"):
            k = sum(s.state in ("reached", "failed") for s in statuses)
            if k < len(GOALS):
                x, y = GOALS[k]
                script.publish(NAV_GOAL, NavGoal(goal_id=k + 1, position=Vector3(x=x, y=y)))

    for topic in TOPICS:
        script.subscribe(topic, lambda m, t=topic: log.append((t.path, m.stamp)))
    script.subscribe(NAV_STATUS, statuses.append)
    script.subscribe(LIDAR, lidar.append)
    script.subscribe(POSE_GT, poses.append)
    script.timer(0.5, send_next)
    hub.run(until=lambda: node.finished, max_time=seconds + 1)
    node.finish()
    return node, log, statuses, lidar, poses


def test_same_seed_same_run_on_the_memory_bus(tmp_path):
    a, log_a, status_a, lidar_a, _ = run(tmp_path / "a", seed=4)
    b, log_b, status_b, lidar_b, _ = run(tmp_path / "b", seed=4)
    assert a.sim.metrics.trajectory == b.sim.metrics.trajectory
    assert a.sim.snapshot() == b.sim.snapshot()
    assert log_a == log_b and status_a == status_b
    assert all(np.array_equal(x.xyz, y.xyz) for x, y in zip(lidar_a, lidar_b, strict=True))
    assert [s.state for s in status_a].count("reached") >= 2
    assert (tmp_path / "a" / "results" / "metrics.json").is_file()
    rows = (tmp_path / "a" / "results" / "trajectory.csv").read_text().splitlines()
    assert rows[0] == "t,x,y,z,yaw,v,class" and len(rows) == len(a.sim.metrics.trajectory) + 1
    _, _, _, lidar_c, _ = run(tmp_path / "c", seed=5, seconds=2.0)
    assert not np.array_equal(lidar_a[0].xyz, lidar_c[0].xyz)  # the seed drives the sensor noise


def test_topics_stamps_and_rates(tmp_path):
    node, log, _, lidar, poses = run(tmp_path, seed=0, seconds=5.0)
    seen = {path for path, _ in log}
    assert seen == {t.path for t in TOPICS}
    stamps = {path: [s for p, s in log if p == path] for path in seen}
    assert np.allclose(np.diff(stamps[POSE_GT.path]), node.config.physics_dt)
    assert np.allclose(np.diff(stamps[LIDAR.path]), 0.2) and np.allclose(np.diff(stamps[RGB.path]), 0.2)
    assert not set(np.round(stamps[LIDAR.path], 3)) & set(np.round(stamps[RGB.path], 3))  # own stamps
    assert np.allclose(np.diff(stamps[METRICS.path]), 1.0)
    for path in (LIDAR.path, RGB.path):  # a pose with the same stamp arrives before each sensor message
        for i, (p, s) in enumerate(log):
            if p == path:
                assert any(q == POSE_GT.path and t == s for q, t in log[:i])
    assert lidar[0].sensor_pose.position.z == 0.75 and lidar[0].header.frame_id == "lidar"
    assert poses[-1].stamp <= 5.0 + 1e-9 and node.finished


def test_run_time_configuration_switches_mud_mode(tmp_path):
    from schemas import ConfigUpdate
    from schemas.keys import CONFIG

    hub = MemoryHub()
    node = SimNode(hub.bus(), sim_config(tmp_path), make_world("box", 0, size=20.0))
    hub.bus().publish(CONFIG, ConfigUpdate(service="sim_bridge", values={"vehicle": {"mud_mode": "crawl"}, "seed": 9}),
                      service="sim_bridge")
    hub.drain()
    assert node.sim.vehicle.settings.mud_mode == "crawl"
    assert node.counters["config_applied"] == 1 and node.counters["config_needs_restart"] == 1
