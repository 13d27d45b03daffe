"""The ROS 2 bridge's settings: domain, distro, frames, and the topic table (ROS topic and type -> SGE topic)."""

from __future__ import annotations

from typing import Literal, Self

from pydantic import BaseModel, ConfigDict, Field, model_validator

from sge.settings import ServiceSettings, service_config

RosType = Literal[
    "sensor_msgs/msg/Image",
    "sensor_msgs/msg/CompressedImage",
    "sensor_msgs/msg/CameraInfo",
    "sensor_msgs/msg/PointCloud2",
    "nav_msgs/msg/Odometry",
]
SgeInput = Literal["rgb", "depth", "camera_info", "lidar", "registered_scan", "odometry", "wheel_odometry"]
ACCEPTS: dict[str, tuple[str, ...]] = {  # the ROS types each SGE input is converted from
    "rgb": ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"),
    "depth": ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage"),
    "camera_info": ("sensor_msgs/msg/CameraInfo",),
    "lidar": ("sensor_msgs/msg/PointCloud2",),
    "registered_scan": ("sensor_msgs/msg/PointCloud2",),
    "odometry": ("nav_msgs/msg/Odometry",),
    "wheel_odometry": ("nav_msgs/msg/Odometry",),
}
FORWARD_OPTICAL = (-0.5, 0.5, -0.5, 0.5)  # x, y, z, w: optical z along base x, optical x along -base y


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class TopicMap(_Section):
    """One row of the topic table: a ROS topic of one type feeds one SGE input."""

    ros: str  # fully qualified ROS name, e.g. /camera/color/image_raw
    type: RosType
    sge: SgeInput
    enabled: bool = True

    @model_validator(mode="after")
    def _type_fits(self) -> Self:
        if self.type not in ACCEPTS[self.sge]:
            raise ValueError(f"{self.ros}: {self.sge} is made from {' or '.join(ACCEPTS[self.sge])}, not {self.type}")
        if not self.ros.startswith("/") or self.ros == "/":
            raise ValueError(f"topic {self.ros!r} must be a fully qualified name (/...)")
        return self


def _cmu_topics() -> list[TopicMap]:
    """The CMU autonomy stack's own state estimate and registered scan, a RealSense-style camera."""
    return [
        TopicMap(ros="/camera/color/image_raw", type="sensor_msgs/msg/Image", sge="rgb"),
        TopicMap(ros="/camera/aligned_depth_to_color/image_raw", type="sensor_msgs/msg/Image", sge="depth"),
        TopicMap(ros="/camera/color/camera_info", type="sensor_msgs/msg/CameraInfo", sge="camera_info"),
        TopicMap(ros="/registered_scan", type="sensor_msgs/msg/PointCloud2", sge="registered_scan"),
        TopicMap(ros="/state_estimation", type="nav_msgs/msg/Odometry", sge="odometry"),
        # the raw sweep, for SGE's own odometry service (kiss_icp) instead of the robot's estimate
        TopicMap(ros="/velodyne_points", type="sensor_msgs/msg/PointCloud2", sge="lidar", enabled=False),
    ]


class CameraSettings(_Section):
    """What a ROS CameraInfo does not say (ROS keeps it in tf)."""

    # the optical frame in the odometry's child frame: x, y, z (m), qx, qy, qz, qw, as
    # `ros2 run tf2_ros tf2_echo <child frame> <camera optical frame>` prints it
    mount: tuple[float, float, float, float, float, float, float] = (0.0, 0.0, 0.0, *FORWARD_OPTICAL)
    depth_min: float = Field(0.2, ge=0)  # m: the depth camera's range
    depth_max: float = Field(10.0, gt=0)


class InputSettings(_Section):
    """The topic table and what converting its messages needs; ``bags.read_bag`` takes this too."""

    topics: list[TopicMap] = Field(default_factory=_cmu_topics)
    camera: CameraSettings = CameraSettings()
    # base_link's origin in the odometry's child frame (the CMU stack's child is its sensor, above the base)
    base_in_child: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # a registered scan carries the odometry pose no older than this as its sensor origin
    sensor_pose_max_age_s: float = Field(0.5, gt=0)

    @model_validator(mode="after")
    def _one_source_each(self) -> Self:
        used = [t.sge for t in self.topics if t.enabled]
        twice = sorted({s for s in used if used.count(s) > 1})
        if twice:
            raise ValueError(f"each SGE input takes one ROS topic; several feed {', '.join(twice)}")
        return self

    def enabled(self) -> list[TopicMap]:
        return [t for t in self.topics if t.enabled]


class GoalOutput(_Section):
    topic: str
    enabled: bool = True


class GoalSettings(_Section):
    """The supervisor's goals to the robot's navigation stack, and when the bridge calls one reached."""

    way_point: GoalOutput = GoalOutput(topic="/way_point")  # geometry_msgs/PointStamped: CMU stack, FAR, TARE
    goal_pose: GoalOutput = GoalOutput(topic="/goal_pose", enabled=False)  # geometry_msgs/PoseStamped: Nav2
    frame_id: str = "map"  # the odometry's frame, in which SGE's goals are
    reach_tolerance_m: float = Field(0.75, gt=0)  # in xy
    level_tolerance_m: float = Field(1.0, gt=0)  # in z: further is another level
    look_ahead_m: float = Field(1.0, gt=0)  # a look goal on /way_point: a point this far along its heading
    look_tolerance_deg: float = Field(10.0, gt=0)


class Ros2Config(ServiceSettings):
    model_config = service_config("ros2_bridge")

    domain_id: int = Field(0, ge=0, le=232)  # ROS_DOMAIN_ID
    # humble: keys and tokens carry TypeHashNotSupported; jazzy/kilted: the RIHS01 hash of the type
    distro: Literal["humble", "jazzy", "kilted"] = "jazzy"
    any_hash: bool = False  # subscribe whatever hash a publisher puts in its key (mixed distros)
    node_name: str = "sge_bridge"
    namespace: str = ""  # ROS namespace of the bridge's node ("" is the root)
    inputs: InputSettings = InputSettings()
    goals: GoalSettings = GoalSettings()
