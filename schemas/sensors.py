"""Camera, LiDAR and localisation messages."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from schemas.base import Array, Finite, Message, Name
from schemas.geometry import Pose, Vector3

MAX_CAMERA_SIDE = 4096  # px, a frame's width or height: past any robot camera (the simulator's is 320 x 240)
CAMERA_FRAME = (MAX_CAMERA_SIDE, MAX_CAMERA_SIDE)
MAX_POINTS = 2_000_000  # per cloud: a 128-beam LiDAR's turn is ~260k points (the simulator's 16 x 900)
MAX_CLASSES = 256  # label ids are uint8


class RgbImage(Message):
    SCHEMA: ClassVar[str] = "sge.RgbImage"
    # H x W x 3, RGB order; wider than a camera, as the sampler's debug image is three frames side by side
    data: Array("uint8", 3, 3, max_len=(MAX_CAMERA_SIDE, 3 * MAX_CAMERA_SIDE))


class DepthImage(Message):
    """Depth along the optical axis in metres; 0 or NaN where there is no return."""

    SCHEMA: ClassVar[str] = "sge.DepthImage"
    data: Array("float32", 2, max_len=CAMERA_FRAME)  # not scanned for finiteness: NaN is a valid "no return"


class LabelImage(Message):
    """Per-pixel class id; ``classes[id]`` names the class (the table travels with the image). A learned
    segmentation may add each pixel's ``confidence`` (probability of its class, 0-1)."""

    SCHEMA: ClassVar[str] = "sge.LabelImage"
    data: Array("uint8", 2, max_len=CAMERA_FRAME)
    classes: list[Name] = Field(default_factory=list, max_length=MAX_CLASSES)
    confidence: Array("float32", 2, max_len=CAMERA_FRAME) | None = None


class CameraInfo(Message):
    """Pinhole intrinsics (optical frame: z forward, x right, y down) and the camera's pose on the base."""

    SCHEMA: ClassVar[str] = "sge.CameraInfo"
    width: int = Field(gt=0, le=MAX_CAMERA_SIDE)
    height: int = Field(gt=0, le=MAX_CAMERA_SIDE)
    fx: float = Field(gt=0, allow_inf_nan=False)
    fy: float = Field(gt=0, allow_inf_nan=False)
    cx: Finite
    cy: Finite
    depth_min: float = Field(0.1, ge=0, allow_inf_nan=False)
    depth_max: float = Field(20.0, gt=0, allow_inf_nan=False)
    mount: Pose = Pose()  # base_link -> camera optical frame


class PointCloud(Message):
    """xyz in ``header.frame_id``; optional per-point time (s, relative to the stamp) and intensity."""

    SCHEMA: ClassVar[str] = "sge.PointCloud"
    xyz: Array("float32", 2, 3, max_len=MAX_POINTS)  # not scanned for finiteness: consumers skip NaN returns
    time: Array("float32", 1, max_len=MAX_POINTS) | None = None
    intensity: Array("float32", 1, max_len=MAX_POINTS) | None = None
    sensor_pose: Pose | None = None  # sensor origin in header.frame_id (registered scans carry it)


class PoseStamped(Message):
    SCHEMA: ClassVar[str] = "sge.PoseStamped"
    pose: Pose = Pose()


# few_points: too little structure to register; degenerate: a horizontal direction the geometry does not
# fix (a straight corridor or tunnel); jump: moved further than the vehicle can drive between two scans;
# wheel_prior: the base's odometry gave the motion prior
OdometryFlag = Literal["few_points", "degenerate", "jump", "wheel_prior"]


class Odometry(Message):
    SCHEMA: ClassVar[str] = "sge.Odometry"
    child_frame_id: Name = "base_link"
    pose: Pose = Pose()
    linear: Vector3 = Vector3()
    angular: Vector3 = Vector3()
    flags: list[OdometryFlag] = Field(default_factory=list, max_length=4)
