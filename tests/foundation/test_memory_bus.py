"""The in-memory bus: same nodes, same seed, same delivery log; a malformed message is dropped and counted."""

import hashlib

import numpy as np

from schemas import Header, LabelImage, PointCloud, Pose, PoseStamped, Vector3, WaypointEvent, encode
from schemas.keys import (
    DIAGNOSTICS,
    LABELS,
    LABELS_GT,
    LIDAR,
    ODOM,
    POSE_GT,
    REGISTERED_SCAN,
    WAYPOINT_EVENTS,
)
from services.odometry.config import OdometryConfig
from services.odometry.node import OdometryNode
from services.segmentation.config import SegmentationConfig
from services.segmentation.node import SegmentationNode
from sge.bus import MemoryHub


class FakeSim:
    """Poses at 20 Hz, scans at 5 Hz, labels at 10 Hz, from a seeded generator, stamped with bus time."""

    def __init__(self, bus, seed: int):
        self.bus, self.rng, self.seq = bus, np.random.default_rng(seed), 0
        bus.timer(0.05, self.pose)
        bus.timer(0.2, self.scan)
        bus.timer(0.1, self.labels)

    def header(self, frame: str) -> Header:
        self.seq += 1
        return Header(stamp=self.bus.now(), frame_id=frame, seq=self.seq)

    def pose(self) -> None:
        x, y = self.rng.normal(size=2)
        self.bus.publish(POSE_GT, PoseStamped(header=self.header("world"), pose=Pose.planar(x, y, yaw=x)))

    def scan(self) -> None:
        xyz = self.rng.normal(size=(50, 3)).astype(np.float32)
        self.bus.publish(LIDAR, PointCloud(header=self.header("lidar"), xyz=xyz))

    def labels(self) -> None:
        data = self.rng.integers(0, 4, size=(6, 8), dtype=np.uint8)
        self.bus.publish(LABELS_GT, LabelImage(header=self.header("camera"), data=data, classes=["a", "b", "c", "d"]))


def record(bus, log: list) -> None:
    def logger(name):
        return lambda msg: log.append((bus.now(), name, msg.header.seq, hashlib.sha1(encode(msg)).hexdigest()))

    for topic in (ODOM, REGISTERED_SCAN, LABELS):
        bus.subscribe(topic, logger(topic.path))
    # Stage timings are wall-clock measurements; everything else in diagnostics is bus state.
    bus.subscribe(DIAGNOSTICS, lambda m: log.append((bus.now(), m.service, m.uptime_s, sorted(m.counters.items()))))


def scenario(seed: int, until: float = 3.025) -> list:  # just past 3 s: float drift of timer stamps
    hub = MemoryHub("robot")
    log: list = []
    record(hub.bus(), log)
    FakeSim(hub.bus(), seed)
    for node in (OdometryNode(hub.bus(), OdometryConfig()), SegmentationNode(hub.bus(), SegmentationConfig())):
        node.bus.timer(1.0, node.publish_diagnostics)
    hub.run(max_time=until)
    return log


def test_two_runs_deliver_the_same_messages_in_the_same_order():
    first, second = scenario(seed=7), scenario(seed=7)
    assert first == second
    kinds = [entry[1] for entry in first]
    assert kinds.count("odometry/odom") == 60  # one per pose, 20 Hz for 3 s
    assert kinds.count("segmentation/labels") == 30
    assert kinds.count("odometry/registered_scan") == 15
    assert kinds.count("odometry") == kinds.count("segmentation") == 3


def test_the_log_depends_on_the_inputs():
    assert scenario(seed=7, until=1.0) != scenario(seed=8, until=1.0)


def test_node_keeps_running_after_a_malformed_message_and_counts_it():
    hub = MemoryHub("robot")
    node = SegmentationNode(hub.bus(), SegmentationConfig())
    out: list[LabelImage] = []
    hub.bus().subscribe(LABELS, out.append)
    key = LABELS_GT.key("robot")
    good = LabelImage(header=Header(seq=5), data=np.ones((2, 3), np.uint8), classes=["x", "y"])
    for payload in (b"\x00garbage that is no message", encode(PoseStamped()), encode(good)):  # PoseStamped: wrong schema
        hub.publish(key, LABELS_GT.stream, payload)
        hub.drain()
    assert [m.header.seq for m in out] == [5]
    assert node.counters["dropped.decode.camera/labels_gt"] == 2
    assert node.counters["received.camera/labels_gt"] == 1
    diagnostics = []
    hub.bus().subscribe(DIAGNOSTICS, diagnostics.append)
    node.publish_diagnostics()
    hub.drain()
    assert diagnostics[0].counters["dropped.decode.camera/labels_gt"] == 2


def test_sensor_streams_keep_the_latest_undelivered_sample_and_control_streams_keep_all():
    hub = MemoryHub("robot")
    sender, receiver = hub.bus(), hub.bus()
    labels, events = [], []
    receiver.subscribe(LABELS, labels.append)
    receiver.subscribe(WAYPOINT_EVENTS, events.append)
    for seq in range(3):
        sender.publish(LABELS, LabelImage(header=Header(seq=seq), data=np.zeros((1, 1), np.uint8), classes=["x"]))
        sender.publish(WAYPOINT_EVENTS, WaypointEvent(header=Header(seq=seq), waypoint_id=seq, position=Vector3(), outcome="visited"))
    hub.drain()
    assert [m.header.seq for m in labels] == [2]  # latest wins, as on Zenoh
    assert [m.header.seq for m in events] == [0, 1, 2]
    assert receiver.counters["overwritten.segmentation/labels"] == 2
    sender.publish(LABELS, LabelImage(header=Header(seq=3), data=np.zeros((1, 1), np.uint8), classes=["x"]))
    hub.drain()
    assert [m.header.seq for m in labels] == [2, 3]  # a delivered sample frees the ring


def test_raw_keys_carry_bytes_and_attachments_and_see_every_topic_message():
    hub = MemoryHub()
    sender, listener = hub.bus(), hub.bus()
    seen = []
    listener.subscribe_raw("sge/robot/**", lambda key, payload, att, _: seen.append((key, att)))
    listener.subscribe_raw("0/way_point/*", lambda key, payload, att, _: seen.append((key, payload, att)))
    for stamp in (1.0, 2.0):  # a sensor topic: a typed subscriber would keep only the last; a raw one gets both
        sender.publish(LABELS_GT, LabelImage(header=Header(stamp=stamp), data=np.zeros((2, 2), np.uint8)))
    sender.publish_raw("0/way_point/x", b"cdr", attachment=b"33 bytes")
    hub.drain()
    assert seen == [(LABELS_GT.key("robot"), None), (LABELS_GT.key("robot"), None), ("0/way_point/x", b"cdr", b"33 bytes")]


def test_a_token_at_a_raw_key_goes_with_its_bus():
    hub = MemoryHub()
    bus = hub.bus()
    bus.declare_token("@ros2_lv/0/abc/0/0/NN/%/%/node")
    assert set(hub.tokens) == {"@ros2_lv/0/abc/0/0/NN/%/%/node"}
    bus.close()
    assert not hub.tokens


def test_a_server_with_nothing_to_say_answers_nothing():
    from schemas.keys import WAYPOINT_EVENTS

    hub = MemoryHub()
    server, client = hub.bus(), hub.bus()
    latest: list = []
    server.serve(WAYPOINT_EVENTS, lambda: latest[-1] if latest else None)
    assert client.request(WAYPOINT_EVENTS) == []
    latest.append(WaypointEvent(waypoint_id=4, outcome="visited", position=Vector3(x=1.0, y=2.0, z=0.0)))
    assert [e.waypoint_id for e in client.request(WAYPOINT_EVENTS)] == [4]
