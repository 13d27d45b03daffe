"""Bags written here with rosbags, read back through the topic table by ``read_bag``."""

import hashlib
import shutil

import numpy as np
import pytest
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from schemas.keys import CAMERA_INFO, DEPTH, ODOM, REGISTERED_SCAN, RGB
from sim_bridge.ros2.bags import BagError, ReadReport, read_bag
from sim_bridge.ros2.config import InputSettings

from . import rosmsgs as ros

DEPTH_M = np.full((4, 6), 2.5, np.float32)
PIXELS = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)


def frames(i: int) -> list[tuple[str, object]]:
    t = 100.0 + i * 0.2
    xyz = np.array([[i, 0, 0], [0, i, 0], [1, 1, 1]], np.float32)
    return [
        ("/camera/color/image_raw", ros.image(PIXELS, "rgb8", stamp=t)),
        ("/camera/aligned_depth_to_color/image_raw", ros.image(DEPTH_M, "32FC1", stamp=t)),
        ("/camera/color/camera_info", ros.camera_info(6, 4, 5.0, 5.0, 3.0, 2.0, stamp=t)),
        ("/registered_scan", ros.cloud({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}, stamp=t)),
        ("/state_estimation", ros.odometry(t, (float(i), 0.0, 0.0))),
        ("/rosout_like", ros.odometry(t, (0.0, 0.0, 0.0))),  # no row in the table
    ]


def write_ros2(path, n=5, plugin=StoragePlugin.MCAP):
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = {}
        for i in range(n):
            for topic, msg in frames(i):
                if topic not in conns:
                    conns[topic] = w.add_connection(topic, msg.__msgtype__, typestore=ros.TS)
                w.write(conns[topic], int((100 + i * 0.2) * 1e9), ros.cdr(msg))
        w.write(conns["/state_estimation"], int(101.5e9), b"\x00\x01\x00\x00broken")  # CDR that does not parse
    return path


def digest(folder) -> str:
    return hashlib.sha256(b"".join(p.read_bytes() for p in sorted(folder.iterdir()))).hexdigest()


@pytest.mark.parametrize("plugin", [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_a_ros2_bag_reads_back_as_sge_messages(tmp_path, plugin):
    bag = write_ros2(tmp_path / "run", plugin=plugin)
    before = digest(bag)
    report = ReadReport()
    out = list(read_bag(bag, InputSettings(), report))
    counts = {topic.path: sum(t is topic for _, t, _ in out) for topic in (RGB, DEPTH, CAMERA_INFO, REGISTERED_SCAN, ODOM)}
    assert counts == {RGB.path: 5, DEPTH.path: 5, CAMERA_INFO.path: 5, REGISTERED_SCAN.path: 5, ODOM.path: 5}
    times = [t for t, _, _ in out]
    assert times == sorted(times) and times[0] == int(100e9)
    rgb = next(m for _, t, m in out if t is RGB)
    np.testing.assert_array_equal(rgb.data, PIXELS)
    scans = [m for _, t, m in out if t is REGISTERED_SCAN]
    # the scan's origin: the latest odometry before it (written after it in the same frame: the one before)
    assert scans[3].xyz[0].tolist() == [3, 0, 0] and scans[3].sensor_pose.position.x == 2.0
    assert scans[0].sensor_pose is None
    assert [m.pose.position.x for _, t, m in out if t is ODOM] == [0, 1, 2, 3, 4]
    assert report.read == 25 and report.counts == {"no_mapping": 1, "dropped.cdr": 1}
    assert any("/rosout_like" in line and "no row" in line for line in report.problems)
    broken = next(line for line in report.problems if "do not parse" in line)
    assert str(bag) in broken and "/state_estimation" in broken and "101500000000 ns" in broken
    assert digest(bag) == before  # nothing written over


def cut_copy(bag, to, keep=0.5):
    shutil.copytree(bag, to)
    [data_file] = [p for p in to.iterdir() if p.suffix in (".mcap", ".db3")]
    data = data_file.read_bytes()
    data_file.write_bytes(data[: int(len(data) * keep)])
    return to


def write_ros2_mcap(path, n):
    """A ROS 2 MCAP file as `ros2 bag record` writes one (profile ros2, CDR), in small chunks."""
    with open(path, "wb") as f:
        w = McapWriter(f, chunk_size=2000)
        w.start(profile="ros2", library="test")
        channels = {}
        for i in range(n):
            for topic, msg in frames(i):
                if topic not in channels:
                    schema = w.register_schema(msg.__msgtype__, "ros2msg", b"")
                    channels[topic] = w.register_channel(topic, "cdr", schema)
                w.add_message(channels[topic], log_time=int((100 + i * 0.2) * 1e9), data=bytes(ros.cdr(msg)),
                              publish_time=0)
        w.finish()
    return path


def test_a_cut_short_mcap_bag_is_read_up_to_the_cut_and_left_as_it_was(tmp_path):
    data = write_ros2_mcap(tmp_path / "run.mcap", n=40).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    report = ReadReport()
    out = list(read_bag(cut, InputSettings(), report))
    assert 5 < sum(t is RGB for _, t, _ in out) < 40  # what came before the cut, converted
    assert report.counts["salvaged"] == 1 and report.counts["truncated"] == 1
    assert str(cut) in report.problems[0] and any("readable up to byte" in line for line in report.problems)
    assert cut.read_bytes() == data[: len(data) // 2]


def test_a_bag_that_cannot_be_read_says_which_file_and_is_left_as_it_was(tmp_path):
    cut = cut_copy(write_ros2(tmp_path / "run", plugin=StoragePlugin.SQLITE3), tmp_path / "cut")
    before = digest(cut)
    with pytest.raises(BagError, match="truncated or corrupt") as e:
        list(read_bag(cut))
    assert str(cut) in str(e.value)
    assert digest(cut) == before
    with pytest.raises(BagError, match="no such bag"):
        list(read_bag(tmp_path / "missing"))


def test_a_ros1_bag_and_its_uppercase_camera_matrix(tmp_path):
    ts1 = get_typestore(Stores.ROS1_NOETIC)
    t = ts1.types
    stamp = t["builtin_interfaces/msg/Time"](sec=5, nanosec=0)
    info = t["sensor_msgs/msg/CameraInfo"](
        header=t["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id="cam"), height=4, width=6,
        distortion_model="plumb_bob", D=np.zeros(5), K=np.array([5.0, 0, 3, 0, 6.0, 2, 0, 0, 1]), R=np.eye(3).ravel(),
        P=np.zeros(12), binning_x=0, binning_y=0,
        roi=t["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False))
    path = tmp_path / "run.bag"
    with Writer1(path) as w:
        conn = w.add_connection("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo", typestore=ts1)
        w.write(conn, 5_000_000_000, ts1.serialize_ros1(info, "sensor_msgs/msg/CameraInfo"))
    [(time_ns, topic, msg)] = list(read_bag(path))
    assert (time_ns, topic, msg.fx, msg.fy, msg.cx, msg.cy, msg.stamp) == (5_000_000_000, CAMERA_INFO, 5.0, 6.0, 3.0,
                                                                          2.0, 5.0)
