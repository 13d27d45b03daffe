"""The bridge node on the in-memory bus: ROS-keyed CDR samples in, SGE topics out; goals out as ROS messages."""

import numpy as np
import pytest

from schemas import Header, NavGoal, Vector3
from schemas.keys import CAMERA_INFO, DEPTH, NAV_GOAL, NAV_STATUS, ODOM, REGISTERED_SCAN, RGB
from sge.bus import MemoryHub
from sim_bridge.ros2.config import Ros2Config
from sim_bridge.ros2.node import Ros2BridgeNode
from sim_bridge.ros2.rmw import Attachment, topic_key

from . import rosmsgs as ros

TOPICS = {"rgb": RGB, "depth": DEPTH, "info": CAMERA_INFO, "scan": REGISTERED_SCAN, "odom": ODOM}
POINT = "geometry_msgs/msg/PointStamped"


class Robot:
    """The bridge on an in-memory bus; the test plays the robot's ROS nodes and the supervisor."""

    def __init__(self, **config):
        self.hub = MemoryHub()
        self.io = self.hub.bus()
        self.got = {name: [] for name in TOPICS} | {"status": []}
        for name, topic in TOPICS.items():
            self.io.subscribe(topic, self.got[name].append)
        self.io.subscribe(NAV_STATUS, self.got["status"].append)
        self.ros_out: list[tuple[str, bytes, bytes]] = []
        for goal_topic in ("way_point", "goal_pose"):  # what the robot's navigation stack would take
            self.io.subscribe_raw(f"3/{goal_topic}/**", lambda key, payload, att, _: self.ros_out.append((key, payload, att)))
        self.config = Ros2Config(domain_id=3, **config)
        self.node = Ros2BridgeNode(self.hub.bus(), self.config)
        self.seq = 0

    def send(self, topic: str, msg, payload: bytes | None = None):
        self.seq += 1
        key = topic_key(3, topic, msg.__msgtype__, ros.TS.hash_rihs01(msg.__msgtype__))
        self.io.publish_raw(key, ros.cdr(msg) if payload is None else payload,
                            Attachment(self.seq, 1_000 * self.seq, bytes(16)).encode())
        self.hub.drain()

    def goal(self, goal_id: int, x: float, y: float, stamp: float = 20.0, **kw):
        self.io.publish(NAV_GOAL, NavGoal(header=Header(stamp=stamp), goal_id=goal_id,
                                          position=Vector3(x=x, y=y, z=0.0), **kw))
        self.hub.drain()


def test_ros_samples_in_become_sge_topics_out():
    r = Robot()
    pixels = np.arange(2 * 3 * 3, dtype=np.uint8).reshape(2, 3, 3)
    r.send("/state_estimation", ros.odometry(10.0, (1.0, 2.0, 0.0)))
    r.send("/camera/color/image_raw", ros.image(pixels[:, :, ::-1], "bgr8", stamp=10.0))
    r.send("/camera/aligned_depth_to_color/image_raw", ros.image(np.full((2, 3), 1500, np.uint16), "16UC1"))
    r.send("/camera/color/camera_info", ros.camera_info(3, 2, 2.0, 2.0, 1.5, 1.0))
    r.send("/registered_scan", ros.cloud({a: np.ones(4, np.float32) for a in "xyz"}, stamp=10.1))
    assert {name: len(msgs) for name, msgs in r.got.items()} == {"rgb": 1, "depth": 1, "info": 1, "scan": 1,
                                                                  "odom": 1, "status": 0}
    np.testing.assert_array_equal(r.got["rgb"][0].data, pixels)
    assert r.got["rgb"][0].header.seq == 2  # the publisher's sequence number, from its attachment
    assert r.got["depth"][0].data[0, 0] == pytest.approx(1.5)
    assert r.got["scan"][0].sensor_pose.position.y == 2.0
    assert r.got["odom"][0].pose.position.x == 1.0


def test_bad_samples_are_counted_and_the_bridge_keeps_going():
    r = Robot()
    r.send("/state_estimation", ros.odometry(1.0, (0.0, 0.0, 0.0)), payload=b"\x00\x01\x00\x00junk")
    r.send("/camera/color/image_raw", ros.image(np.zeros((2, 2, 3), np.uint8), "yuv422"))
    r.io.publish_raw(topic_key(3, "/state_estimation", "nav_msgs/msg/Odometry",
                               ros.TS.hash_rihs01("nav_msgs/msg/Odometry")), ros.cdr(ros.odometry(2.0, (5.0, 0, 0))))
    r.hub.drain()  # no attachment: not from rmw_zenoh, still taken
    counters = r.node.counters
    assert (counters["dropped.cdr"], counters["dropped.encoding"], counters["ros2.no_attachment"]) == (1, 1, 1)
    assert [m.pose.position.x for m in r.got["odom"]] == [5.0]


def test_a_goal_goes_out_on_way_point_and_its_result_comes_back():
    r = Robot()
    r.send("/state_estimation", ros.odometry(10.0, (0.0, 0.0, 0.0)))
    r.goal(1, 6.0, -2.0)
    [(key, payload, attachment)] = r.ros_out
    assert key == f"3/way_point/geometry_msgs::msg::dds_::PointStamped_/{ros.TS.hash_rihs01(POINT)}"
    point = ros.TS.deserialize_cdr(payload, POINT)
    assert (point.point.x, point.point.y, point.header.frame_id, point.header.stamp.sec) == (6.0, -2.0, "map", 20)
    att = Attachment.decode(attachment)
    assert (att.sequence, att.timestamp_ns) == (1, 20_000_000_000)
    assert [(s.goal_id, s.state, s.distance_remaining) for s in r.got["status"]] == [(1, "active", pytest.approx(40 ** 0.5))]
    r.send("/state_estimation", ros.odometry(30.0, (3.0, -1.0, 0.0)))
    assert len(r.got["status"]) == 1  # on its way
    r.send("/state_estimation", ros.odometry(31.0, (5.6, -2.1, 0.0)))
    assert [(s.goal_id, s.state, s.stamp) for s in r.got["status"][1:]] == [(1, "reached", 31.0)]
    r.goal(2, 9.0, 0.0, stamp=32.0)
    r.goal(3, 1.0, 0.0, stamp=33.0)  # preempts 2
    assert [(s.goal_id, s.state, s.reason) for s in r.got["status"][2:]] == [
        (2, "active", ""), (2, "failed", "preempted"), (3, "active", "")]
    assert [Attachment.decode(a).sequence for _, _, a in r.ros_out] == [1, 2, 3]


def test_look_goals_nav2_poses_and_the_graph_tokens():
    r = Robot(goals={"goal_pose": {"topic": "/goal_pose", "enabled": True}}, namespace="/rover")
    r.send("/state_estimation", ros.odometry(10.0, (1.0, 1.0, 0.0)))
    r.goal(4, 1.0, 1.0, kind="look", yaw=np.pi / 2)
    by_type = {key.split("/")[-2]: payload for key, payload, _ in r.ros_out}
    point = ros.TS.deserialize_cdr(by_type["geometry_msgs::msg::dds_::PointStamped_"], POINT).point
    assert (point.x, point.y) == pytest.approx((1.0, 2.0))  # look_ahead_m along the heading
    pose = ros.TS.deserialize_cdr(by_type["geometry_msgs::msg::dds_::PoseStamped_"], "geometry_msgs/msg/PoseStamped")
    assert 2 * np.arctan2(pose.pose.orientation.z, pose.pose.orientation.w) == pytest.approx(np.pi / 2)
    yaw = np.pi / 2
    r.send("/state_estimation", ros.odometry(11.0, (1.0, 1.0, 0.0), (0, 0, np.sin(yaw / 2), np.cos(yaw / 2))))
    assert [s.state for s in r.got["status"]] == ["active", "reached"]
    tokens = sorted(r.hub.tokens)
    assert sum(t.split("/")[5] == "NN" for t in tokens) == 1
    assert all(t.startswith("@ros2_lv/3/") and t.split("/")[7] == "%rover" for t in tokens)
    kinds = sorted((t.split("/")[5], t.split("/")[9]) for t in tokens if t.split("/")[5] != "NN")
    assert kinds == sorted([("MS", "%camera%color%image_raw"), ("MS", "%camera%aligned_depth_to_color%image_raw"),
                            ("MS", "%camera%color%camera_info"), ("MS", "%registered_scan"),
                            ("MS", "%state_estimation"), ("MP", "%way_point"), ("MP", "%goal_pose")])


def test_humble_keys_carry_no_hash():
    r = Robot(distro="humble")
    r.goal(1, 2.0, 0.0)
    assert r.ros_out[0][0] == "3/way_point/geometry_msgs::msg::dds_::PointStamped_/TypeHashNotSupported"
    assert all(t.split("/")[11] == "TypeHashNotSupported" for t in r.hub.tokens if t.split("/")[5] != "NN")
