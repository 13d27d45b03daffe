"""ROS messages built and serialised by rosbags, parsed and converted by the bridge (and goals the other way)."""

import math

import cv2
import numpy as np
import pytest

from schemas import Header, NavGoal, Vector3
from sim_bridge.ros2.config import InputSettings, TopicMap
from sim_bridge.ros2.convert import deserialize, point_stamped, pose_stamped, to_sge
from sim_bridge.ros2.errors import ConversionError

from . import rosmsgs as ros

RNG = np.random.default_rng(3)
PIXELS = RNG.integers(0, 256, (6, 5, 4), dtype=np.uint8)  # R, G, B, A
INPUTS = InputSettings()


def through_cdr(msg, sge: str, inputs: InputSettings = INPUTS):
    """What the bridge makes of this message after rosbags has serialised it."""
    row = TopicMap(ros="/t", type=msg.__msgtype__, sge=sge)
    return to_sge(row, deserialize(ros.TS, ros.cdr(msg), row.type), inputs, seq=4)


@pytest.mark.parametrize("encoding,channels", [("rgb8", [0, 1, 2]), ("bgr8", [2, 1, 0]), ("rgba8", [0, 1, 2, 3]),
                                               ("bgra8", [2, 1, 0, 3]), ("mono8", [0])])
def test_colour_encodings_with_row_padding(encoding, channels):
    stored = PIXELS[:, :, channels]  # what the camera would store in this encoding
    out = through_cdr(ros.image(stored, encoding, stamp=12.25, pad=3), "rgb")
    expected = np.repeat(PIXELS[:, :, :1], 3, axis=2) if encoding == "mono8" else PIXELS[:, :, :3]
    np.testing.assert_array_equal(out.data, expected)
    assert (out.stamp, out.header.frame_id, out.header.seq) == (12.25, "camera", 4)


def test_depth_in_metres_and_in_millimetres():
    metres = RNG.uniform(0.3, 9.0, (4, 7)).astype(np.float32)
    metres[1, 2] = np.nan  # no return
    out = through_cdr(ros.image(metres, "32FC1", pad=4), "depth")
    np.testing.assert_array_equal(out.data, metres)
    mm = np.array([[0, 1000, 65535], [250, 4321, 7]], np.uint16)
    for bigendian in (False, True):
        stored = mm.astype(">u2" if bigendian else "<u2")
        out = through_cdr(ros.image(stored, "16UC1", pad=2, bigendian=bigendian), "depth")
        np.testing.assert_allclose(out.data, mm / 1000.0, rtol=1e-6)
        assert out.data.dtype == np.float32 and out.data[0, 0] == 0.0


def test_compressed_colour_and_depth():
    rgb = PIXELS[:, :, :3]
    png = cv2.imencode(".png", rgb[:, :, ::-1])[1].tobytes()
    out = through_cdr(ros.compressed(png, "rgb8; png compressed bgr8"), "rgb")
    np.testing.assert_array_equal(out.data, rgb)
    smooth = np.full((16, 16, 3), (200, 40, 90), np.uint8)
    jpeg = cv2.imencode(".jpg", smooth[:, :, ::-1])[1].tobytes()
    out = through_cdr(ros.compressed(jpeg, "jpeg"), "rgb")
    assert np.abs(out.data.astype(int) - smooth).max() <= 3  # lossy
    mm = np.array([[0, 1500], [2500, 800]], np.uint16)
    blob = bytes(12) + cv2.imencode(".png", mm)[1].tobytes()  # compressedDepth: 12-byte header, 16-bit PNG
    depth = TopicMap(ros="/d", type="sensor_msgs/msg/CompressedImage", sge="depth")
    out = to_sge(depth, deserialize(ros.TS, ros.cdr(ros.compressed(blob, "16UC1; compressedDepth png")), depth.type),
                 INPUTS)
    np.testing.assert_allclose(out.data, mm / 1000.0, rtol=1e-6)


def test_camera_info_intrinsics_and_the_configured_mount():
    inputs = InputSettings(camera={"mount": (0.3, 0.0, 0.6, -0.5, 0.5, -0.5, 0.5), "depth_max": 8.0})
    out = through_cdr(ros.camera_info(640, 480, 610.5, 611.0, 320.2, 241.7), "camera_info", inputs)
    assert (out.width, out.height, out.fx, out.fy, out.cx, out.cy) == (640, 480, 610.5, 611.0, 320.2, 241.7)
    assert out.depth_max == 8.0 and out.mount.position.x == 0.3
    optical_z = out.mount.matrix()[:3, 2]
    np.testing.assert_allclose(optical_z, [1, 0, 0], atol=1e-9)  # the camera looks along the base's x


def test_point_cloud_fields_at_their_offsets_nan_points_dropped():
    xyz = RNG.normal(0, 5, (6, 3)).astype(np.float32)
    xyz[2] = np.nan
    cols = {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "intensity": np.arange(6, dtype=np.float32),
            "time": np.linspace(0, 0.1, 6).astype(np.float32)}  # Velodyne: float32 s after the stamp
    for bigendian in (False, True):
        out = through_cdr(ros.cloud(cols, stamp=50.0, pad=5, bigendian=bigendian, height=2), "registered_scan")
        keep = [0, 1, 3, 4, 5]
        np.testing.assert_array_equal(out.xyz, xyz[keep])
        np.testing.assert_array_equal(out.intensity, np.arange(6)[keep])
        np.testing.assert_allclose(out.time, np.linspace(0, 0.1, 6)[keep], atol=1e-7)


@pytest.mark.parametrize("name,values", [
    ("t", np.array([0, 25_000_000, 50_000_000, 99_000_000], np.uint32)),  # Ouster: uint32 ns after the stamp
    ("timestamp", 1_700_000_000.0 + np.array([0.0, 0.025, 0.05, 0.099])),  # Hesai: float64 absolute s
    ("timestamp", (1_700_000_000.0 + np.array([0.0, 0.025, 0.05, 0.099])) * 1e9),  # Livox: float64 absolute ns
])
def test_point_times_of_the_usual_drivers_become_seconds_after_the_stamp(name, values):
    xyz = np.ones((4, 3), np.float64)  # float64 coordinates too
    out = through_cdr(ros.cloud({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], name: values},
                                stamp=1_700_000_000.0), "lidar")
    np.testing.assert_allclose(out.time, [0.0, 0.025, 0.05, 0.099], atol=2e-6)
    assert out.xyz.dtype == np.float32 and out.intensity is None


def test_one_time_for_every_point_is_no_time():
    cols = {a: np.ones(3, np.float32) for a in "xyz"} | {"time": np.zeros(3, np.float32)}
    assert through_cdr(ros.cloud(cols), "lidar").time is None


def test_odometry_pose_and_twist_into_the_odometry_frame():
    yaw = math.pi / 2
    msg = ros.odometry(7.5, (1.0, 2.0, 0.75), (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)), linear=(1.0, 0, 0),
                       angular=(0, 0, 0.3))
    out = through_cdr(msg, "odometry", InputSettings(base_in_child=(0.0, 0.0, -0.75)))
    np.testing.assert_allclose(out.pose.position.array(), [1.0, 2.0, 0.0], atol=1e-9)
    assert out.pose.yaw == pytest.approx(yaw) and out.child_frame_id == "sensor" and out.stamp == 7.5
    np.testing.assert_allclose(out.linear.array(), [0.0, 1.0, 0.0], atol=1e-9)  # forward is +y when facing +y
    assert out.angular.z == pytest.approx(0.3)


def test_goals_serialise_to_what_rosbags_reads_back():
    goal = NavGoal(header=Header(stamp=1234.5), goal_id=3, position=Vector3(x=4.0, y=-2.5, z=0.25))
    back = ros.TS.deserialize_cdr(ros.cdr(point_stamped(ros.TS, goal, "map")), "geometry_msgs/msg/PointStamped")
    assert (back.point.x, back.point.y, back.point.z, back.header.frame_id) == (4.0, -2.5, 0.25, "map")
    assert (back.header.stamp.sec, back.header.stamp.nanosec) == (1234, 500_000_000)
    pose = ros.TS.deserialize_cdr(ros.cdr(pose_stamped(ros.TS, goal, "map", yaw=math.pi / 2)),
                                  "geometry_msgs/msg/PoseStamped")
    assert (pose.pose.position.x, pose.pose.position.y) == (4.0, -2.5)
    assert 2 * math.atan2(pose.pose.orientation.z, pose.pose.orientation.w) == pytest.approx(math.pi / 2)


def _bad_data(msg):
    msg.data = msg.data[:-1]
    return msg


def _short_step(msg):
    msg.step = 4
    return msg


BAD = [
    ("encoding", lambda: (ros.image(PIXELS[:, :, :3], "yuv422"), "rgb")),
    ("encoding", lambda: (ros.image(PIXELS[:, :, 0], "mono8"), "depth")),
    ("size", lambda: (_bad_data(ros.image(PIXELS[:, :, :3], "rgb8")), "rgb")),
    ("size", lambda: (_short_step(ros.image(PIXELS[:, :, :3], "rgb8")), "rgb")),
    ("decode", lambda: (ros.compressed(b"not a jpeg", "jpeg"), "rgb")),
    ("intrinsics", lambda: (ros.camera_info(640, 480, 0.0, 0.0, 320, 240), "camera_info")),
    ("field", lambda: (ros.cloud({"x": np.ones(3, np.float32), "y": np.ones(3, np.float32)}), "lidar")),
    ("size", lambda: (_bad_data(ros.cloud({a: np.ones(3, np.float32) for a in "xyz"})), "lidar")),
    ("nan", lambda: (ros.odometry(1.0, (np.nan, 0.0, 0.0)), "odometry")),
    ("quaternion", lambda: (ros.odometry(1.0, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)), "odometry")),
]


@pytest.mark.parametrize("reason,make", BAD)
def test_bad_input_raises_one_typed_error(reason, make):
    msg, sge = make()
    with pytest.raises(ConversionError) as e:
        through_cdr(msg, sge)
    assert e.value.reason == reason and str(e.value)


def test_a_field_past_the_point_and_cdr_that_does_not_parse():
    msg = ros.cloud({a: np.ones(3, np.float32) for a in "xyz"})
    msg.fields[2].offset = 10  # 4 bytes at 10 in a 12-byte point
    with pytest.raises(ConversionError, match="runs past point_step") as e:
        through_cdr(msg, "lidar")
    assert e.value.reason == "size"
    good = ros.cdr(ros.odometry(1.0, (0.0, 0.0, 0.0)))
    for payload in (b"", b"\x00\x01\x00\x00garbage", good[: len(good) // 2]):
        with pytest.raises(ConversionError) as e:
            deserialize(ros.TS, payload, "nav_msgs/msg/Odometry")
        assert e.value.reason == "cdr" and "nav_msgs/msg/Odometry" in str(e.value)
