"""Register scans with the pose at their stamp (ground truth source)."""

from __future__ import annotations

import numpy as np

from schemas import Header, Odometry, PointCloud, Pose, PoseStamped


def odometry_from_pose(msg: PoseStamped, previous: PoseStamped | None) -> Odometry:
    linear = np.zeros(3)
    yaw_rate = 0.0
    if previous is not None and msg.stamp > previous.stamp:
        dt = msg.stamp - previous.stamp
        linear = (msg.pose.position.array() - previous.pose.position.array()) / dt
        yaw_rate = float(np.angle(np.exp(1j * (msg.pose.yaw - previous.pose.yaw)))) / dt
    return Odometry(
        header=Header(stamp=msg.stamp, frame_id="world", seq=msg.header.seq),
        pose=msg.pose,
        linear={"x": linear[0], "y": linear[1], "z": linear[2]},
        angular={"z": yaw_rate},
    )


def register(scan: PointCloud, world_T_base: Pose) -> PointCloud:
    """Scan in its sensor frame (``sensor_pose`` = base -> sensor) to the world frame."""
    base_T_sensor = scan.sensor_pose.matrix() if scan.sensor_pose is not None else np.eye(4)
    world_T_sensor = world_T_base.matrix() @ base_T_sensor
    xyz = scan.xyz.astype(np.float64) @ world_T_sensor[:3, :3].T + world_T_sensor[:3, 3]
    return PointCloud(
        header=Header(stamp=scan.stamp, frame_id="world", seq=scan.header.seq),
        xyz=xyz.astype(np.float32),
        time=scan.time,
        intensity=scan.intensity,
        sensor_pose=Pose.from_matrix(world_T_sensor),
    )
