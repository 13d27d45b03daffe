"""ROS messages (rosbags typestore objects) <-> SGE messages. Pure: no transport.

In: camera images (raw and compressed), camera info, point clouds, odometry (``to_sge``).
Out: a NavGoal as geometry_msgs/PointStamped (the CMU stack's /way_point) and PoseStamped (Nav2).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import ValidationError

from schemas import Header, Message, NavGoal, Odometry, Pose, Quaternion, Vector3
from schemas.base import MAX_COORDINATE, MAX_STAMP
from sim_bridge.ros2 import clouds, images
from sim_bridge.ros2.config import InputSettings, TopicMap
from sim_bridge.ros2.errors import ConversionError

QUATERNION_SLACK = 0.1  # |norm - 1| a driver's rounding may leave; beyond it the orientation is garbage


def deserialize(typestore, payload: bytes, ros_type: str):
    """CDR bytes (with their 4-byte encapsulation header) -> a rosbags message object."""
    try:
        return typestore.deserialize_cdr(payload, ros_type)
    except Exception as e:  # rosbags raises struct, index, value and its own errors on bad bytes
        raise ConversionError("cdr", f"{len(payload)} bytes that do not parse as {ros_type}: "
                                     f"{type(e).__name__}: {e}") from None


def header_of(ros_header, seq: int = 0) -> Header:
    stamp = float(ros_header.stamp.sec) + float(ros_header.stamp.nanosec) * 1e-9
    if not (math.isfinite(stamp) and abs(stamp) <= MAX_STAMP):
        raise ConversionError("stamp", f"stamp {stamp!r} s")
    return Header(stamp=stamp, frame_id=ros_header.frame_id[:256], seq=max(int(seq), 0))


def _finite(values: list[float], what: str) -> list[float]:
    if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE for v in values):
        raise ConversionError("nan", f"{what} {values} is not finite (or past {MAX_COORDINATE:g} m)")
    return values


def odometry_from_ros(msg, header: Header, base_in_child=(0.0, 0.0, 0.0)) -> Odometry:
    """nav_msgs/Odometry: the child frame's pose in the header's frame, its twist in the child frame (as
    REP-105 has it) -> SGE Odometry of base_link, velocities in the odometry frame."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    xyz = _finite([p.x, p.y, p.z], "position")
    quat = np.array(_finite([q.x, q.y, q.z, q.w], "orientation"))
    norm = float(np.linalg.norm(quat))
    if abs(norm - 1.0) > QUATERNION_SLACK:
        raise ConversionError("quaternion", f"orientation {quat.tolist()} has norm {norm:.3g}, not 1")
    qx, qy, qz, qw = (quat / norm).tolist()
    pose = Pose(position=Vector3(x=xyz[0], y=xyz[1], z=xyz[2]), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw))
    if any(base_in_child):
        offset = np.eye(4)
        offset[:3, 3] = base_in_child
        pose = Pose.from_matrix(pose.matrix() @ offset)
    rotation = pose.matrix()[:3, :3]
    t = msg.twist.twist
    linear = rotation @ np.array(_finite([t.linear.x, t.linear.y, t.linear.z], "linear velocity"))
    angular = rotation @ np.array(_finite([t.angular.x, t.angular.y, t.angular.z], "angular velocity"))
    return Odometry(header=header, child_frame_id=(msg.child_frame_id or "base_link")[:256], pose=pose,
                    linear=Vector3.of(linear), angular=Vector3.of(angular))


def to_sge(topic: TopicMap, msg, inputs: InputSettings, seq: int = 0) -> Message:
    """The SGE message for one ROS message of this table row; ``ConversionError`` if it cannot be one."""
    header = header_of(msg.header, seq)
    try:
        if topic.sge == "rgb":
            compressed = topic.type == "sensor_msgs/msg/CompressedImage"
            return images.rgb_from_compressed(msg, header) if compressed else images.rgb_from_image(msg, header)
        if topic.sge == "depth":
            compressed = topic.type == "sensor_msgs/msg/CompressedImage"
            return images.depth_from_compressed(msg, header) if compressed else images.depth_from_image(msg, header)
        if topic.sge == "camera_info":
            return images.camera_info(msg, header, inputs.camera)
        if topic.sge in ("lidar", "registered_scan"):
            return clouds.cloud_from_ros(msg, header)
        return odometry_from_ros(msg, header, inputs.base_in_child)
    except AttributeError as e:  # a message of another type than the table says
        raise ConversionError("field", f"{topic.type} without {e.name!r}") from None
    except ValidationError as e:
        raise ConversionError("invalid", f"not a valid SGE message: {e.errors()[0]['msg']}") from None


def ros_time(typestore, stamp: float):
    sec = math.floor(stamp)
    nanosec = min(int(round((stamp - sec) * 1e9)), 999_999_999)
    return typestore.types["builtin_interfaces/msg/Time"](sec=int(sec), nanosec=nanosec)


def _ros_header(typestore, stamp: float, frame_id: str):
    return typestore.types["std_msgs/msg/Header"](stamp=ros_time(typestore, stamp), frame_id=frame_id)


def point_stamped(typestore, goal: NavGoal, frame_id: str, point: np.ndarray | None = None):
    """geometry_msgs/PointStamped of the goal (or of ``point``: where a look goal's heading leads)."""
    x, y, z = (goal.position.array() if point is None else np.asarray(point, float)).tolist()
    return typestore.types["geometry_msgs/msg/PointStamped"](
        header=_ros_header(typestore, goal.stamp, frame_id),
        point=typestore.types["geometry_msgs/msg/Point"](x=x, y=y, z=z))


def pose_stamped(typestore, goal: NavGoal, frame_id: str, yaw: float = 0.0):
    """geometry_msgs/PoseStamped of the goal, heading ``yaw`` (a look goal's own; else towards it)."""
    t = typestore.types
    p = goal.position
    return t["geometry_msgs/msg/PoseStamped"](
        header=_ros_header(typestore, goal.stamp, frame_id),
        pose=t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=p.x, y=p.y, z=p.z),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))))
