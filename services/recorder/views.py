"""SGE messages as Foxglove's published schemas, so the Foxglove app draws a recording or a live mission
with no plugin: images, point clouds, transforms, and scene entities for the exploration's state.

Each converter returns ``(channel, message)`` pairs; channels are ``/``-rooted names that read as the
SGE topic they come from.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from foxglove import messages as fg

from schemas import (
    CameraInfo,
    DepthImage,
    ExploredUpdate,
    LabelImage,
    Message,
    Odometry,
    PointCloud,
    PoseStamped,
)
from schemas.classes import PALETTE
from schemas.geometry import Pose
from schemas.keys import (
    CAMERA_INFO,
    CANDIDATES,
    DEPTH,
    EXPLORED,
    LABELS,
    LABELS_GT,
    LIDAR,
    NAV_GOAL,
    ODOM,
    PLAN,
    POSE_GT,
    REGISTERED_SCAN,
    RELOCATION_GRAPH,
    RGB,
    SAMPLER_DEBUG,
    TABOO,
    WAYPOINTS,
    Topic,
)
from services.recorder.scene import (
    EXPLORED_CUBE,
    at,
    candidates,
    cubes,
    goal,
    graph,
    plan,
    scene_entity,
    taboo,
    timestamp,
    waypoints,
)

View = tuple[str, object]  # (Foxglove channel, a foxglove.messages object)
TF = "/tf"
WORLD = "world"
UNKNOWN_CLASS = (255, 0, 255)  # a class the palette does not name: loud on purpose


def fg_pose(pose: Pose) -> fg.Pose:
    p, q = pose.position, pose.orientation
    return fg.Pose(position=fg.Vector3(x=p.x, y=p.y, z=p.z), orientation=fg.Quaternion(x=q.x, y=q.y, z=q.z, w=q.w))


@functools.cache
def label_colours(classes: tuple[str, ...]) -> np.ndarray:
    """(256, 3) uint8, read-only: the palette's colour for each class id of this image's own table (made
    once per table)."""
    lut = np.tile(np.array(UNKNOWN_CLASS, np.uint8), (256, 1))
    for i, name in enumerate(classes[:256]):
        lut[i] = PALETTE.get(name, UNKNOWN_CLASS)
    lut.flags.writeable = False
    return lut


def raw_image(msg: Message, data: np.ndarray, encoding: str) -> fg.RawImage:
    h, w = data.shape[:2]
    return fg.RawImage(timestamp=timestamp(msg.stamp), frame_id=msg.header.frame_id, width=w, height=h,
                       encoding=encoding, step=data.strides[0], data=np.ascontiguousarray(data).tobytes())


def point_cloud(msg: PointCloud) -> fg.PointCloud:
    xyz = np.asarray(msg.xyz, np.float32)
    fields = [fg.PackedElementField(name=n, offset=4 * i, type=fg.PackedElementFieldNumericType.Float32)
              for i, n in enumerate("xyz")]
    columns = [xyz]
    if msg.intensity is not None and len(msg.intensity) == len(xyz):
        fields.append(fg.PackedElementField(name="intensity", offset=12, type=fg.PackedElementFieldNumericType.Float32))
        columns.append(np.asarray(msg.intensity, np.float32)[:, None])
    packed = np.ascontiguousarray(np.hstack(columns))
    return fg.PointCloud(timestamp=timestamp(msg.stamp), frame_id=msg.header.frame_id, pose=at(0, 0, 0),
                         point_stride=4 * packed.shape[1], fields=fields, data=packed.tobytes())


Converter = Callable[[Message], list[View]]


def single(channel: str, kind: type, make: Callable[[Message], object]) -> tuple[Converter, dict[str, type]]:
    """A table entry for a topic drawn on one channel."""
    return (lambda msg: [(channel, make(msg))]), {channel: kind}


def rgb(msg: Message) -> fg.RawImage:
    return raw_image(msg, msg.data, "rgb8")


def labels(msg: LabelImage) -> fg.RawImage:
    return raw_image(msg, label_colours(tuple(msg.classes)).take(msg.data, axis=0), "rgb8")


def depth(msg: DepthImage) -> fg.RawImage:
    return raw_image(msg, np.asarray(msg.data, np.float32), "32FC1")


class FoxgloveViews:
    """Converts SGE messages; the explored set arrives in batches, so its entities accumulate by batch."""

    def __init__(self):
        self._explored_batches = 0
        scene = fg.SceneUpdate
        # topic: (converter, the channels it writes and their Foxglove message type)
        self._table: dict[Topic, tuple[Converter, dict[str, type]]] = {
            RGB: single("/camera/rgb", fg.RawImage, rgb),
            DEPTH: single("/camera/depth", fg.RawImage, depth),
            LABELS: single("/segmentation/labels", fg.RawImage, labels),
            LABELS_GT: single("/camera/labels_gt", fg.RawImage, labels),
            SAMPLER_DEBUG: single("/sampler/debug", fg.RawImage, rgb),
            CAMERA_INFO: (self._camera, {"/camera/calibration": fg.CameraCalibration, TF: fg.FrameTransform}),
            LIDAR: single("/lidar/points", fg.PointCloud, point_cloud),
            REGISTERED_SCAN: single("/odometry/registered_scan", fg.PointCloud, point_cloud),
            ODOM: (self._odometry, {"/odometry/pose": fg.PoseInFrame, TF: fg.FrameTransform}),
            POSE_GT: single("/sim/pose_gt", fg.PoseInFrame, pose_in_frame),
            CANDIDATES: single("/scene/candidates", scene, candidates),
            WAYPOINTS: single("/scene/waypoints", scene, waypoints),
            PLAN: single("/scene/plan", scene, plan),
            NAV_GOAL: single("/scene/goal", scene, goal),
            TABOO: single("/scene/taboo", scene, taboo),
            RELOCATION_GRAPH: single("/scene/relocation_graph", scene, graph),
            EXPLORED: single("/scene/explored", scene, self._explored),
        }

    def channels(self) -> dict[str, type]:
        """Every channel a view may be written on, with its Foxglove message type."""
        return {c: t for _, channels in self._table.values() for c, t in channels.items()}

    def channels_of(self, topic: Topic) -> tuple[str, ...]:
        entry = self._table.get(topic)
        return tuple(entry[1]) if entry else ()

    def convert(self, topic: Topic, msg: Message) -> list[View]:
        entry = self._table.get(topic)
        return entry[0](msg) if entry else []

    @staticmethod
    def _camera(msg: CameraInfo) -> list[View]:
        k = [msg.fx, 0.0, msg.cx, 0.0, msg.fy, msg.cy, 0.0, 0.0, 1.0]
        p = [msg.fx, 0.0, msg.cx, 0.0, 0.0, msg.fy, msg.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
        calibration = fg.CameraCalibration(
            timestamp=timestamp(msg.stamp), frame_id=msg.header.frame_id, width=msg.width, height=msg.height,
            distortion_model="plumb_bob", D=[0.0] * 5, K=k, R=[1.0, 0, 0, 0, 1.0, 0, 0, 0, 1.0], P=p)
        mount = transform(msg.stamp, "base_link", msg.header.frame_id, msg.mount)
        return [("/camera/calibration", calibration), (TF, mount)]

    @staticmethod
    def _odometry(msg: Odometry) -> list[View]:
        frame = msg.header.frame_id
        views = [("/odometry/pose", pose_in_frame(msg)), (TF, transform(msg.stamp, frame, msg.child_frame_id, msg.pose))]
        if frame != WORLD:  # the services work in the odometry's frame, and call it "world"
            views.append((TF, transform(msg.stamp, frame, WORLD, Pose())))
        return views

    def _explored(self, msg: ExploredUpdate) -> fg.SceneUpdate:
        # the whole set replaces what was drawn; a batch of new voxels is an entity of its own
        deletions = [fg.SceneEntityDeletion(timestamp=timestamp(msg.stamp), type=fg.SceneEntityDeletionType.All)]
        entities = []
        if len(msg.voxels):
            self._explored_batches += 1
            centres = (np.asarray(msg.voxels, float) + 0.5) * msg.voxel_size
            entities = [scene_entity(msg, f"explored/{self._explored_batches}",
                                     cubes=cubes(centres, msg.voxel_size, EXPLORED_CUBE))]
        return fg.SceneUpdate(deletions=deletions if msg.full else [], entities=entities)


def pose_in_frame(msg: PoseStamped | Odometry) -> fg.PoseInFrame:
    return fg.PoseInFrame(timestamp=timestamp(msg.stamp), frame_id=msg.header.frame_id, pose=fg_pose(msg.pose))


def transform(stamp: float, parent: str, child: str, pose: Pose) -> fg.FrameTransform:
    p, q = pose.position, pose.orientation
    return fg.FrameTransform(timestamp=timestamp(stamp), parent_frame_id=parent, child_frame_id=child,
                             translation=fg.Vector3(x=p.x, y=p.y, z=p.z),
                             rotation=fg.Quaternion(x=q.x, y=q.y, z=q.z, w=q.w))
