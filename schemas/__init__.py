"""SGE messages: pydantic models, the key registry and the wire codec."""

from schemas.base import Array, Header, Message
from schemas.codec import DecodeError, decode, encode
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
from schemas.geometry import Pose, Quaternion, Vector3
from schemas.sensors import CameraInfo, DepthImage, LabelImage, Odometry, PointCloud, PoseStamped, RgbImage
from schemas.system import ConfigUpdate, Diagnostics, Sequenced, SimClock, SimMetrics, StageTiming, SyncReply

__all__ = [
    "Array", "CameraInfo", "ConfigUpdate", "DecodeError", "DepthImage", "Diagnostics", "ExploredUpdate",
    "HazardPoints", "Header", "LabelImage", "Message", "MissionProgress", "NavGoal", "NavStatus", "Odometry", "Plan",
    "PointCloud", "Pose", "PoseStamped", "Quaternion", "RelocationGraph", "RevokedWaypoints", "RgbImage", "Sequenced",
    "SimClock", "SimMetrics", "StageTiming", "SyncReply", "TabooList", "ValidatedWaypoints", "Vector3", "WaypointCandidates",
    "WaypointEvent", "decode", "encode",
]
