from schemas import PointCloud, PoseStamped
from schemas.keys import LIDAR, ODOM, POSE_GT, REGISTERED_SCAN
from services.odometry.config import OdometryConfig
from services.odometry.core import odometry_from_pose, register
from sge.bus import Bus
from sge.node import Node
from sge.pose_buffer import PoseBuffer, StalePose


class OdometryNode(Node):
    name = "odometry"

    def __init__(self, bus: Bus, config: OdometryConfig):
        super().__init__(bus, config)
        self.poses = PoseBuffer(config.pose_buffer)
        self.last: PoseStamped | None = None
        bus.subscribe(POSE_GT, self.on_pose)
        bus.subscribe(LIDAR, self.on_scan)

    def on_pose(self, msg: PoseStamped) -> None:
        self.poses.add(msg.stamp, msg.pose)
        self.bus.publish(ODOM, odometry_from_pose(msg, self.last))
        self.last = msg

    def on_scan(self, scan: PointCloud) -> None:
        try:
            pose = self.poses.at(scan.stamp, self.config.max_pose_age_s)
        except StalePose as e:
            self.count("dropped.stale_pose", "dropped scan at %.3f: %s", scan.stamp, e)
            return
        with self.timings.stage("register"):
            registered = register(scan, pose)
        self.bus.publish(REGISTERED_SCAN, registered)
