"""Every key expression bound to its model, in one registry. Keys are ``sge/<robot>/<path>``."""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from schemas.base import Message
from schemas.exploration import (
    ExploredUpdate,
    HazardPoints,
    MissionProgress,
    NavGoal,
    NavStatus,
    Plan,
    RelocationGraph,
    RevokedWaypoints,
    TabooList,
    ValidatedWaypoints,
    WaypointCandidates,
    WaypointEvent,
)
from schemas.sensors import CameraInfo, DepthImage, LabelImage, Odometry, PointCloud, PoseStamped, RgbImage
from schemas.system import ConfigUpdate, Diagnostics, Sequenced, SimClock, SimMetrics, SyncReply


class Stream(Enum):
    """SENSOR: latest wins, may drop under congestion. CONTROL: every message, in order, never dropped."""

    SENSOR = "sensor"
    CONTROL = "control"


@dataclass(frozen=True)
class Topic:
    path: str
    model: type[Message]
    stream: Stream = Stream.CONTROL
    per_service: bool = False  # key ends in /<service>

    def key(self, robot: str, service: str | None = None) -> str:
        if self.per_service:
            return f"sge/{robot}/{self.path}/{service or '*'}"
        return f"sge/{robot}/{self.path}"


RGB = Topic("camera/rgb", RgbImage, Stream.SENSOR)
DEPTH = Topic("camera/depth", DepthImage, Stream.SENSOR)
CAMERA_INFO = Topic("camera/info", CameraInfo, Stream.SENSOR)
LABELS_GT = Topic("camera/labels_gt", LabelImage, Stream.SENSOR)
LABELS = Topic("segmentation/labels", LabelImage, Stream.SENSOR)
LIDAR = Topic("lidar/points", PointCloud, Stream.SENSOR)
POSE_GT = Topic("sim/pose_gt", PoseStamped, Stream.SENSOR)
WHEEL_ODOM = Topic("base/wheel_odom", Odometry, Stream.SENSOR)  # the base's own odometry (integrated wheel speeds)
ODOM_RESET = Topic("odometry/reset", PoseStamped)  # restart the estimate from this pose
CLOCK = Topic("sim/clock", SimClock, Stream.SENSOR)
METRICS = Topic("sim/metrics", SimMetrics)
ODOM = Topic("odometry/odom", Odometry, Stream.SENSOR)
REGISTERED_SCAN = Topic("odometry/registered_scan", PointCloud, Stream.SENSOR)
SAMPLER_DEBUG = Topic("sampler/debug", RgbImage, Stream.SENSOR)
CANDIDATES = Topic("sampler/candidates", WaypointCandidates)
HAZARDS = Topic("sampler/hazards", HazardPoints)
WAYPOINTS = Topic("validator/waypoints", ValidatedWaypoints)
REVOKED = Topic("validator/revoked", RevokedWaypoints)
PLAN = Topic("planner/plan", Plan)
NAV_GOAL = Topic("nav/goal", NavGoal)
NAV_STATUS = Topic("nav/status", NavStatus)
WAYPOINT_EVENTS = Topic("supervisor/waypoint_events", WaypointEvent)
TABOO = Topic("supervisor/taboo", TabooList)
EXPLORED = Topic("supervisor/explored", ExploredUpdate)
RELOCATION_GRAPH = Topic("supervisor/relocation_graph", RelocationGraph)
PROGRESS = Topic("supervisor/progress", MissionProgress)
DIAGNOSTICS = Topic("diagnostics", Diagnostics, per_service=True)
CONFIG = Topic("config", ConfigUpdate, per_service=True)
SYNC = Topic("sync", SyncReply, per_service=True)  # queried by a lock-stepped simulator
DELIVER = Topic("deliver", Sequenced, per_service=True)  # queried by a sequencing simulator
HEALTH = "sge/{robot}/health/{service}"  # liveliness tokens

TOPICS: tuple[Topic, ...] = tuple(v for v in dict(globals()).values() if isinstance(v, Topic))
MODELS: dict[str, type[Message]] = {t.model.SCHEMA: t.model for t in TOPICS}
_BY_PATH: dict[str, Topic] = {t.path: t for t in TOPICS}


def parse_key(key: str) -> tuple[str, Topic, str | None] | None:
    """``sge/<robot>/<path>[/<service>]`` -> (robot, topic, service); None for a key that is no topic's."""
    parts = key.split("/")
    if len(parts) < 3 or parts[0] != "sge":
        return None
    path = "/".join(parts[2:])
    if (topic := _BY_PATH.get(path)) is not None and not topic.per_service:
        return parts[1], topic, None
    head, _, service = path.rpartition("/")
    if (topic := _BY_PATH.get(head)) is not None and topic.per_service and service:
        return parts[1], topic, service
    return None
