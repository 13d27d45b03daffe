import numpy as np

from schemas import Header, Odometry, PointCloud, Pose, PoseStamped
from schemas.keys import LIDAR, ODOM, ODOM_RESET, POSE_GT, REGISTERED_SCAN, WHEEL_ODOM
from services.odometry.config import OdometryConfig
from services.odometry.core import BadSweep, odometry_from_pose, register, span
from services.odometry.lidar_odometry import Estimate, LidarOdometry
from sge.bus import Bus
from sge.node import Node
from sge.pose_buffer import PoseBuffer, StalePose


class OdometryNode(Node):
    """kiss_icp: the robot's own estimate from LiDAR (and the base's odometry as prior); ground_truth:
    the simulator's pose, for benchmarks. Either publishes odometry and the world-frame sweep."""

    name = "odometry"

    def __init__(self, bus: Bus, config: OdometryConfig):
        super().__init__(bus, config)
        self.poses = PoseBuffer(config.pose_buffer)
        self.last: PoseStamped | None = None
        self.lidar: LidarOdometry | None = None
        if config.source == "ground_truth":
            bus.subscribe(POSE_GT, self.on_pose)
        else:
            self.lidar = LidarOdometry(config)
            self.log.info("kiss_icp odometry; the odometry frame starts at x, y, z, yaw = %s", config.initial_pose)
            bus.subscribe(ODOM_RESET, self.on_reset)
            if config.wheel_prior:
                bus.subscribe(WHEEL_ODOM, self.on_wheel)
        bus.subscribe(LIDAR, self.on_scan)

    def on_pose(self, msg: PoseStamped) -> None:
        self.poses.add(msg.stamp, msg.pose)
        self.bus.publish(ODOM, odometry_from_pose(msg, self.last))
        self.last = msg

    def on_wheel(self, msg: Odometry) -> None:
        self.poses.add(msg.stamp, msg.pose)

    def on_reset(self, msg: PoseStamped) -> None:
        self.lidar.reset(msg.pose.matrix())
        self.counters["resets"] += 1
        self.log.warning("estimate restarted from %s at %.3f s", msg.pose.position.array().round(3).tolist(), msg.stamp)

    def on_scan(self, scan: PointCloud) -> None:
        if self.lidar is None:
            self._register_ground_truth(scan)
            return
        base_T_sensor = scan.sensor_pose.matrix() if scan.sensor_pose is not None else np.eye(4)
        try:
            with self.timings.stage("register"):
                estimate = self.lidar.register(scan.stamp, scan.xyz, scan.time, base_T_sensor, self._prior(scan))
        except BadSweep as e:
            self.count(f"dropped.{e.reason}", "dropped sweep at %.3f: %s", scan.stamp, e)
            return
        for flag in estimate.flags:
            if flag != "wheel_prior":
                self.count(f"health.{flag}", "sweep ending %.3f: %s", estimate.stamp, flag)
        self._publish(estimate, scan.header.seq)

    def _prior(self, scan: PointCloud) -> np.ndarray | None:
        """The base's motion by its own odometry since the last sweep's end, when both ends are known."""
        last = self.lidar.last
        if not self.config.wheel_prior or last is None or scan.time is None or len(scan.time) == 0:
            return None
        try:
            before = self.poses.at(last.stamp, self.config.wheel_max_age_s).matrix()
            now = self.poses.at(scan.stamp + float(np.nanmax(scan.time)), self.config.wheel_max_age_s).matrix()
        except (StalePose, ValueError):
            return None
        return np.linalg.inv(before) @ now

    def _publish(self, estimate: Estimate, seq: int) -> None:
        previous = self.last
        pose = PoseStamped(header=Header(stamp=estimate.stamp, frame_id="odom", seq=seq),
                           pose=Pose.from_matrix(estimate.odom_T_base))
        odometry = odometry_from_pose(pose, previous)
        self.bus.publish(ODOM, odometry.model_copy(update={"flags": estimate.flags}))
        self.last = pose
        self.bus.publish(REGISTERED_SCAN, PointCloud(header=Header(stamp=estimate.stamp, frame_id="odom", seq=seq),
                                                     xyz=estimate.points,
                                                     sensor_pose=Pose.from_matrix(estimate.odom_T_sensor)))

    def _register_ground_truth(self, scan: PointCloud) -> None:
        try:
            stamps, poses = self.poses.covering(*span(scan, self.config.max_sweep_s), self.config.max_pose_age_s)
        except BadSweep as e:
            self.count(f"dropped.{e.reason}", "dropped scan at %.3f: %s", scan.stamp, e)
            return
        except StalePose as e:
            self.count("dropped.stale_pose", "dropped scan at %.3f: %s", scan.stamp, e)
            return
        with self.timings.stage("register"):
            registered = register(scan, np.array(stamps), poses)
        self.bus.publish(REGISTERED_SCAN, registered)
