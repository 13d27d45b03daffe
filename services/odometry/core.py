"""Ground-truth source: odometry from the simulator's pose, sweeps registered with the pose at each point's time."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from schemas import Header, Odometry, PointCloud, Pose, PoseStamped
from schemas.geometry import wrap_angle


def odometry_from_pose(msg: PoseStamped, previous: PoseStamped | None) -> Odometry:
    linear = np.zeros(3)
    yaw_rate = 0.0
    if previous is not None and msg.stamp > previous.stamp:
        dt = msg.stamp - previous.stamp
        linear = (msg.pose.position.array() - previous.pose.position.array()) / dt
        yaw_rate = float(wrap_angle(msg.pose.yaw - previous.pose.yaw)) / dt
    return Odometry(
        header=Header(stamp=msg.stamp, frame_id="world", seq=msg.header.seq),
        pose=msg.pose,
        linear={"x": linear[0], "y": linear[1], "z": linear[2]},
        angular={"z": yaw_rate},
    )


class BadSweep(ValueError):
    """A sweep no source can use; ``reason`` names the counter."""

    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason = reason


def check_times(times: np.ndarray | None, points: int, max_sweep_s: float) -> None:
    """Per-point times, if any: one per point, finite, within one sweep's length of the stamp."""
    if times is None:
        return
    if len(times) != points:
        raise BadSweep("bad_point_times", f"{len(times)} point times for {points} points")
    if points and not (np.isfinite(times).all() and np.abs(times).max() <= max_sweep_s):
        raise BadSweep("bad_point_times", f"point times not finite or beyond {max_sweep_s} s of the stamp")


def span(scan: PointCloud, max_sweep_s: float) -> tuple[float, float]:
    """The first and last point's time (the stamp for a sweep without times); BadSweep for bad times."""
    check_times(scan.time, len(scan.xyz), max_sweep_s)
    if scan.time is None or len(scan.time) == 0:
        return scan.stamp, scan.stamp
    return scan.stamp + float(scan.time.min()), scan.stamp + float(scan.time.max())


def register(scan: PointCloud, stamps: np.ndarray, poses: list[Pose]) -> PointCloud:
    """A sweep in its sensor frame (``sensor_pose`` = base -> sensor) to the world frame, each point with
    the base pose at its own time (interpolated between ``poses`` at ``stamps``, which cover the sweep);
    stamped at the sweep's end, with the sensor's pose then."""
    base_T_sensor = scan.sensor_pose.matrix() if scan.sensor_pose is not None else np.eye(4)
    times = scan.stamp + (scan.time.astype(np.float64) if scan.time is not None else np.zeros(len(scan.xyz)))
    end = float(times.max()) if len(times) else scan.stamp
    if len(poses) == 1:  # a pose for the whole sweep
        stamps, poses = np.array([stamps[0], stamps[0] + 1.0]), poses * 2
    matrices = np.array([p.matrix() for p in poses])
    at = np.clip(np.append(times, end), stamps[0], stamps[-1])
    moments, which = np.unique(at, return_inverse=True)  # a sweep's points share their column's time
    rotations = Slerp(stamps, Rotation.from_matrix(matrices[:, :3, :3]))(moments)[which]
    positions = np.column_stack([np.interp(at, stamps, matrices[:, k, 3]) for k in range(3)])
    in_base = scan.xyz.astype(np.float64) @ base_T_sensor[:3, :3].T + base_T_sensor[:3, 3]
    world_T_base = np.eye(4)
    world_T_base[:3, :3], world_T_base[:3, 3] = rotations[-1].as_matrix(), positions[-1]
    return PointCloud(
        header=Header(stamp=end, frame_id="world", seq=scan.header.seq),
        xyz=(rotations[:-1].apply(in_base) + positions[:-1] if len(in_base) else in_base).astype(np.float32),
        intensity=scan.intensity,
        sensor_pose=Pose.from_matrix(world_T_base @ base_T_sensor),
    )
