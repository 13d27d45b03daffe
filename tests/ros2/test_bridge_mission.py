"""A robot's ROS 2 bag through the bridge: the real services over real Zenoh on 127.0.0.1 (scouting off)
choose goals from it, and what the bridge puts on /way_point decodes with rosbags into those goals.

The test plays the bag as rmw_zenoh nodes would publish it: each message's CDR on its rmw_zenoh key, with
the 33-byte attachment. Segmentation runs its model (a robot has no oracle labels); the CMU stack's own
/state_estimation and /registered_scan stand in for SGE's odometry service.
"""

from __future__ import annotations

import math
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from rosbags.highlevel import AnyReader

from schemas.keys import NAV_GOAL
from sge.bus.session import ZenohBus
from sge.settings import ZenohSettings
from sim_bridge.ros2.rmw import Attachment, topic_key
from tests.foundation.conftest import free_port

from . import rosmsgs as ros
from .sim_bag import record

REPO = Path(__file__).resolve().parents[2]
SERVICES = {"segmentation": "services.segmentation", "sampler": "services.sampler", "validator": "services.validator",
            "planner": "services.planner", "supervisor": "services.supervisor", "ros2_bridge": "sim_bridge.ros2"}
BAG_S, DOMAIN = 8.0, 0
START_S = 120  # six Python processes importing torch, numba and OR-Tools at once on two busy cores
WAY_POINT = "geometry_msgs/msg/PointStamped"


def config(path: Path, port: int, **values) -> Path:
    zenoh = {"mode": "peer", "listen": ["tcp/127.0.0.1:0"], "connect": [f"tcp/127.0.0.1:{port}"]}
    path.write_text(yaml.safe_dump({"robot": "robot", "zenoh": zenoh, **values}))
    return path


@pytest.fixture
def processes():
    started: list[subprocess.Popen] = []
    yield started
    for proc in started:  # each in its own process group: ours to end
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def start(processes, tmp: Path, name: str, argv: list[str]) -> None:
    log = open(tmp / f"{name}.log", "w")
    processes.append(subprocess.Popen([sys.executable, *argv], cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
                                      env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True))


def play(bus: ZenohBus, bag: Path) -> int:
    """Publish the bag in real time, as its ROS publishers did: CDR on rmw_zenoh keys, with attachments."""
    sent, sequence = 0, {}
    with AnyReader([bag]) as reader:
        start_ns, wall0 = reader.start_time, time.monotonic()
        for conn, t, raw in reader.messages():
            time.sleep(max(0.0, (t - start_ns) * 1e-9 - (time.monotonic() - wall0)))
            sequence[conn.topic] = sequence.get(conn.topic, 0) + 1
            key = topic_key(DOMAIN, conn.topic, conn.msgtype, ros.TS.hash_rihs01(conn.msgtype))
            bus.publish_raw(key, bytes(raw), Attachment(sequence[conn.topic], t, bytes(16)).encode())
            sent += 1
    return sent


def wait_for(bus: ZenohBus | None, condition, seconds: float) -> bool:
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline and not condition():
        bus.spin(lambda: False, max_seconds=0.2) if bus else time.sleep(0.2)
    return condition()


def port_open(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) == 0


def logs(tmp: Path) -> str:
    return "\n".join(f"--- {p.name}\n{p.read_text()[-1500:]}" for p in sorted(tmp.glob("*.log")))


@pytest.mark.system
def test_a_ros2_bag_through_the_bridge_gives_way_points_that_are_the_supervisors_goals(tmp_path, processes):
    bag, camera = record(tmp_path / "bag", BAG_S)
    port = free_port()
    start(processes, tmp_path, "router", ["-m", "sge.router", "--config", str(REPO / "deploy/zenoh/router.json5"),
                                          "--listen", f"tcp/127.0.0.1:{port}"])
    assert wait_for(None, lambda: port_open(port), 20), logs(tmp_path)
    values = {"segmentation": {"mode": "model", "threads": 1}, "planner": {"state_dir": str(tmp_path / "state")},
              "ros2_bridge": {"domain_id": DOMAIN, "inputs": {"camera": camera}}}
    for name, module in SERVICES.items():
        cfg = config(tmp_path / f"{name}.yaml", port, **values.get(name, {}))
        start(processes, tmp_path, name, ["-m", module, "--config", str(cfg), "--max-seconds", "240"])

    bus = ZenohBus("robot", ZenohSettings(mode="peer", connect=[f"tcp/127.0.0.1:{port}"], listen=[]))
    goals, way_points = [], []
    try:
        bus.subscribe(NAV_GOAL, goals.append)
        way_point_key = topic_key(DOMAIN, "/way_point", WAY_POINT, ros.TS.hash_rihs01(WAY_POINT))
        bus.subscribe_raw(way_point_key, lambda key, payload, att, _: way_points.append((payload, att)))
        assert wait_for(bus, lambda: set(SERVICES) <= bus.alive(timeout=0.5), START_S), (
            f"not alive after {START_S} s: {sorted(set(SERVICES) - bus.alive(timeout=0.5))}\n{logs(tmp_path)}")
        assert any(t.startswith(f"@ros2_lv/{DOMAIN}/") for t in liveliness(bus)), "the bridge is not in the ROS graph"
        assert play(bus, bag) > 200
        assert wait_for(bus, lambda: goals and len(way_points) >= len(goals), 40), logs(tmp_path)
        wait_for(bus, lambda: False, 1.0)  # a goal still on its way
    finally:
        bus.close()
    decoded = [ros.TS.deserialize_cdr(payload, WAY_POINT) for payload, _ in way_points]
    assert any(g.kind == "explore" for g in goals), [g.kind for g in goals]
    pairs = [(g, p) for g, p in zip(goals, decoded, strict=False) if not g.cancel]  # both in the order sent
    assert pairs and len(decoded) >= len(goals)
    for goal, point in pairs:
        assert (point.point.x, point.point.y, point.point.z) == pytest.approx(expected(goal), abs=1e-9), goal
        assert point.header.frame_id == "map"
        assert point.header.stamp.sec + point.header.stamp.nanosec * 1e-9 == pytest.approx(goal.stamp, abs=1e-6)
    assert [Attachment.decode(att).sequence for _, att in way_points] == list(range(1, len(way_points) + 1))
    print(f"{len(goals)} goals ({', '.join(g.kind for g in goals)}), {len(way_points)} /way_point messages")


def expected(goal) -> tuple[float, float, float]:
    """Where /way_point sends the robot for this goal: the goal, or 1 m along a look goal's heading."""
    x, y, z = goal.position.array()
    if goal.kind == "look":
        return x + math.cos(goal.yaw), y + math.sin(goal.yaw), z
    return x, y, z


def liveliness(bus: ZenohBus) -> list[str]:
    """Keys of the ROS graph's tokens now (a ROS 2 node's graph cache asks the same at start)."""
    replies = bus.session.liveliness().get("@ros2_lv/**", timeout=1.0)
    return [str(r.ok.key_expr) for r in replies if r.ok is not None]
