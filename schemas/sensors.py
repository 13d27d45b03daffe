"""Camera, LiDAR and localisation messages."""

from __future__ import annotations

from typing import ClassVar

from pydantic import Field

from schemas.base import Array, Message
from schemas.geometry import Pose, Vector3


class RgbImage(Message):
    SCHEMA: ClassVar[str] = "sge.RgbImage"
    data: Array("uint8", 3, 3)  # H x W x 3, RGB order


class DepthImage(Message):
    """Depth along the optical axis in metres; 0 or NaN where there is no return."""

    SCHEMA: ClassVar[str] = "sge.DepthImage"
    data: Array("float32", 2)


class LabelImage(Message):
    """Per-pixel class id; ``classes[id]`` names the class (the table travels with the image). A learned
    segmentation may add each pixel's ``confidence`` (probability of its class, 0-1)."""

    SCHEMA: ClassVar[str] = "sge.LabelImage"
    data: Array("uint8", 2)
    classes: list[str] = Field(default_factory=list)
    confidence: Array("float32", 2) | None = None


class CameraInfo(Message):
    """Pinhole intrinsics (optical frame: z forward, x right, y down) and the camera's pose on the base."""

    SCHEMA: ClassVar[str] = "sge.CameraInfo"
    width: int = Field(gt=0)
    height: int = Field(gt=0)
    fx: float = Field(gt=0)
    fy: float = Field(gt=0)
    cx: float
    cy: float
    depth_min: float = 0.1
    depth_max: float = 20.0
    mount: Pose = Pose()  # base_link -> camera optical frame


class PointCloud(Message):
    """xyz in ``header.frame_id``; optional per-point time (s, relative to the stamp) and intensity."""

    SCHEMA: ClassVar[str] = "sge.PointCloud"
    xyz: Array("float32", 2, 3)
    time: Array("float32", 1) | None = None
    intensity: Array("float32", 1) | None = None
    sensor_pose: Pose | None = None  # sensor origin in header.frame_id (registered scans carry it)


class PoseStamped(Message):
    SCHEMA: ClassVar[str] = "sge.PoseStamped"
    pose: Pose = Pose()


class Odometry(Message):
    SCHEMA: ClassVar[str] = "sge.Odometry"
    child_frame_id: str = "base_link"
    pose: Pose = Pose()
    linear: Vector3 = Vector3()
    angular: Vector3 = Vector3()
