"""A ROS 2 bag of the simulator's own renders, as the CMU autonomy stack and a RealSense driver would record
it: camera RGB, aligned depth, camera info, the registered scan (map frame) and the state estimate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer

from schemas.keys import CAMERA_INFO, DEPTH, LIDAR, POSE_GT, RGB
from sim_bridge.config import SimConfig
from sim_bridge.sim import Simulator

from . import rosmsgs as ros


def _registered(scan, world_T_base: np.ndarray) -> np.ndarray:
    world_T_sensor = world_T_base @ scan.sensor_pose.matrix()
    return (scan.xyz.astype(np.float64) @ world_T_sensor[:3, :3].T + world_T_sensor[:3, 3]).astype(np.float32)


def _ros_messages(topic, msg, world_T_base):
    if topic is POSE_GT:
        q = msg.pose.orientation
        p = msg.pose.position
        yield "/state_estimation", ros.odometry(msg.stamp, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w), child="base_link")
    elif topic is LIDAR and world_T_base is not None:
        xyz = _registered(msg, world_T_base)
        yield "/registered_scan", ros.cloud({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]}, stamp=msg.stamp)
    elif topic is CAMERA_INFO:
        yield "/camera/color/camera_info", ros.camera_info(msg.width, msg.height, msg.fx, msg.fy, msg.cx, msg.cy,
                                                           stamp=msg.stamp)
    elif topic is RGB:
        yield "/camera/color/image_raw", ros.image(msg.data, "rgb8", stamp=msg.stamp)
    elif topic is DEPTH:
        yield "/camera/aligned_depth_to_color/image_raw", ros.image(msg.data, "32FC1", stamp=msg.stamp)


def record(path: Path, seconds: float, world: str = "box") -> tuple[Path, dict]:
    """Write the bag (MCAP); returns it and the camera settings the bridge needs (mount, depth range)."""
    sim = Simulator(SimConfig(world=world, explorable_volume=False, results_dir=str(path.parent / "sim")))
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        while sim.time < seconds:
            world_T_base = None
            for topic, msg in sim.step():
                if topic is POSE_GT:
                    world_T_base = msg.pose.matrix()
                for name, ros_msg in _ros_messages(topic, msg, world_T_base):
                    if name not in conns:
                        conns[name] = writer.add_connection(name, ros_msg.__msgtype__, typestore=ros.TS)
                    writer.write(conns[name], int(round(msg.stamp * 1e9)), ros.cdr(ros_msg))
    m = sim.camera.mount
    mount = (m.position.x, m.position.y, m.position.z, m.orientation.x, m.orientation.y, m.orientation.z,
             m.orientation.w)
    return path, {"mount": mount, "depth_min": sim.config.camera.depth_min, "depth_max": sim.config.camera.depth_max}
