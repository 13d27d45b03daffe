from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from schemas import (
    CameraInfo,
    DepthImage,
    ExploredUpdate,
    HazardPoints,
    Header,
    LabelImage,
    Odometry,
    RgbImage,
    WaypointCandidates,
)
from schemas.keys import CAMERA_INFO, CANDIDATES, DEPTH, EXPLORED, HAZARDS, LABELS, ODOM, SAMPLER_DEBUG
from schemas.regions import ExploredVoxels
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler, SamplerError, Selection, first_outside, warm_up
from services.sampler.hazards import one_per_cell
from services.sampler.panels import figure3
from services.sampler.projection import pixels_to_world
from services.sampler.state import STATE_FILE, load_rng, save_rng
from sge.bus import Bus
from sge.node import Node
from sge.pose_buffer import PoseBuffer, StalePose
from sge.state_files import CorruptState, move_aside


@dataclass
class Pending:
    """A sampled frame waiting for the pose at its stamp (the pose may arrive after the images)."""

    header: Header
    selection: Selection
    camera: CameraInfo


class SamplerNode(Node):
    name = "sampler"

    def __init__(self, bus: Bus, config: SamplerConfig):
        super().__init__(bus, config)
        warm_up(config)  # compile or load the kernels now, not on the first frame
        self.sampler = Sampler(config)
        self.redo: tuple[float, dict] | None = None  # (stamp, RNG state before it) of the last frame drawn
        self.frames = self._restore()  # frames drawn for this mission, by this sampler and those before it
        self.poses = PoseBuffer(config.pose_buffer)
        self.camera: CameraInfo | None = None
        self.labels: deque[LabelImage] = deque()
        self.depths: deque[DepthImage] = deque()
        self.pending: deque[Pending] = deque()
        self.newest_depth = -np.inf  # stamp of the latest depth image
        self.explored = ExploredVoxels()  # the supervisor's, for explored_draws
        self._warned: set[str] = set()
        bus.subscribe(CAMERA_INFO, self.on_camera_info)
        bus.subscribe(ODOM, self.on_odom)
        bus.subscribe(LABELS, self.on_labels)
        bus.subscribe(DEPTH, self.on_depth)
        bus.subscribe(EXPLORED, self.on_explored)
        if config.explored_draws > 1:  # the region so far; later it arrives as it grows
            for msg in bus.request(EXPLORED, timeout=0.5):
                self.on_explored(msg)

    def _restore(self) -> int:
        """The RNG where a sampler before this one left it; a file that does not restore is moved aside."""
        if self.config.state_dir is None:
            return 0
        try:
            restored = load_rng(self.sampler.rng, self.config.seed, self.config.state_dir)
        except CorruptState as e:
            self.counters[f"state_rejected.{e.reason}"] += 1
            aside = move_aside(self.config.state_dir / STATE_FILE)
            self.log.warning("drawing from the seed: rejected state file (%s, %s): %s", e.reason,
                             f"moved to {aside.name}" if aside else "could not be moved aside", e)
            return 0
        if restored is None:
            return 0
        self.counters["state_restored"] += 1
        self.log.info("restored the RNG after %d frames from %s", restored.frames, self.config.state_dir / STATE_FILE)
        if restored.before_last is not None:
            self.redo = (restored.last_stamp, restored.before_last)
        return restored.frames

    def _redraw(self, stamp: float) -> dict:
        """The RNG's state before this frame; the one before it was drawn last time, if it comes again."""
        redo, self.redo = self.redo, None
        if redo is not None and redo[0] == stamp:
            self.sampler.rng.bit_generator.state = redo[1]
            self.frames -= 1
            self.counters["frames_redrawn"] += 1
        return self.sampler.rng.bit_generator.state

    def _save(self, stamp: float, before: dict) -> None:
        self.frames += 1
        if self.config.state_dir is None:
            return
        try:
            save_rng(self.sampler.rng, self.config.seed, self.frames, self.config.state_dir, stamp, before)
        except OSError as e:
            self.count("state_save_failed", "could not save the RNG's state: %s", e)

    def reconfigure(self, config: SamplerConfig) -> None:
        self.sampler.reconfigure(config)
        self.poses.size = config.pose_buffer
        self.log.info("configuration applied; next frame uses it")

    def on_camera_info(self, msg: CameraInfo) -> None:
        self.camera = msg

    def on_explored(self, msg: ExploredUpdate) -> None:
        self.explored.update(msg.voxel_size, msg.voxels, msg.full)

    def on_odom(self, msg: Odometry) -> None:
        self.poses.add(msg.stamp, msg.pose)
        self._publish_ready()

    def on_labels(self, msg: LabelImage) -> None:
        age_ms = 1e3 * (self.newest_depth - msg.stamp)
        if age_ms > self.config.max_label_age_ms:
            self._drop("stale_labels", msg.stamp, f"labels {age_ms:.0f} ms older than the newest depth image")
            return
        depth = self._take_match(self.depths, msg.stamp)
        if depth is None:
            self._keep(self.labels, msg, "labels")
        else:
            self._frame(msg, depth)

    def on_depth(self, msg: DepthImage) -> None:
        self.newest_depth = msg.stamp  # the latest, not the largest: a restarted clock starts again
        labels = self._take_match(self.labels, msg.stamp)
        if labels is None:
            self._keep(self.depths, msg, "depth")
        else:
            self._frame(labels, msg)

    def _take_match(self, queue: deque, stamp: float):
        for msg in queue:
            if abs(msg.stamp - stamp) <= self.config.pair_tolerance_s:
                queue.remove(msg)
                return msg
        return None

    def _keep(self, queue: deque, msg, what: str) -> None:
        queue.append(msg)
        while len(queue) > self.config.pair_queue:
            old = queue.popleft()
            self._drop(f"unpaired_{what}", old.stamp, f"no image to pair the {what} with arrived")

    def _frame(self, labels: LabelImage, depth: DepthImage) -> None:
        if self.camera is None:
            self._drop("no_camera_info", labels.stamp, "no camera info yet")
            return
        before = self._redraw(labels.stamp)
        try:
            with self.timings.stage("select"):
                selection = self.sampler.select(labels.data, depth.data, labels.classes, self.camera, labels.confidence,
                                                 self.config.explored_draws)
        except SamplerError as e:
            self._drop(e.reason, labels.stamp, str(e))
            return
        finally:
            self._save(labels.stamp, before)
        self._note_inputs(selection, labels)
        header = Header(stamp=labels.stamp, frame_id="world", seq=labels.header.seq)
        if self.config.debug:
            with self.timings.stage("debug_panels"):
                panels = figure3(labels.data, labels.classes, selection.U, selection.pixels)
            self.bus.publish(SAMPLER_DEBUG, RgbImage(header=header.model_copy(update={"frame_id": "camera"}), data=panels))
        self.counters["refused.crossing_hazard"] += selection.crossing_hazard
        self.counters["ignored.doubtful_pixels"] += selection.doubtful
        if selection.empty:
            self.counters["empty_candidates"] += 1
            self.log.debug("no candidates at %.3f: %s", labels.stamp, selection.reason)
            self.bus.publish(CANDIDATES, _candidates(header, np.zeros((0, 3)), selection))
        if not selection.empty or selection.has_hazards:
            self.pending.append(Pending(header, selection, self.camera))
        self._publish_ready()

    def _publish_ready(self) -> None:
        """Project and publish frames whose pose is known; drop those whose pose will not come."""
        newest = self.poses.stamps[-1] if self.poses.stamps else -np.inf
        for p in list(self.pending):
            try:
                pose = self.poses.at(p.header.stamp, self.config.max_pose_age_s)
            except StalePose as e:
                if newest >= p.header.stamp:  # poses have moved past the frame: none will fit now
                    self.pending.remove(p)
                    self._drop_stale(p, e)
                continue
            self.pending.remove(p)
            s = p.selection
            try:
                with self.timings.stage("project"):
                    points = pixels_to_world(s.pixels, s.depth, p.camera, pose)
                    hazards = pixels_to_world(s.hazard_pixels, s.hazard_depth, p.camera, pose)
            except ValueError as e:  # a pose or mount whose quaternion is not a rotation
                self._drop("bad_pose", p.header.stamp, str(e))
                continue
            if not s.empty:
                self._publish_candidates(p.header, points, s)
            if s.has_hazards:
                cell = self.config.hazard_cell
                self.bus.publish(HAZARDS, HazardPoints(header=p.header, points=one_per_cell(hazards, cell), cell=cell))
        while len(self.pending) > self.config.max_pending_frames:
            p = self.pending.popleft()
            self._drop_stale(p, StalePose("newer frames are waiting"))

    def _publish_candidates(self, header: Header, points: np.ndarray, s: Selection) -> None:
        """The first m draws outside the explored region (with explored_draws > 1), else every draw."""
        if self.config.explored_draws == 1:
            self.bus.publish(CANDIDATES, _candidates(header, points, s))
            return
        inside = self.explored.contains(points, self.config.explored_z_tolerance)
        keep = first_outside(inside, self.config.m)
        self.counters["refused.explored"] += int((inside & (np.cumsum(~inside) < self.config.m)).sum())
        reason = "" if keep.any() else f"all {len(points)} draws on explored ground"
        self.bus.publish(CANDIDATES, _candidates(header, points, s, keep, reason))

    def _drop_stale(self, p: Pending, e: StalePose) -> None:
        self._drop("stale_pose", p.header.stamp, str(e))

    def _drop(self, reason: str, stamp: float, why: str) -> None:
        self.count(f"dropped.{reason}", "dropped frame at %.3f: %s", stamp, why)

    def _note_inputs(self, s: Selection, labels: LabelImage) -> None:
        if s.unknown_present:
            self.counters["unknown_class"] += 1
            self._warn_once(f"classes without a role, given {self.config.unknown_class_role.role}: {s.unknown_present}")
        if s.ids_beyond_table:
            self.counters["label_id_beyond_table"] += 1
            self._warn_once(f"label ids beyond the {len(labels.classes)}-name class table")

    def _warn_once(self, text: str) -> None:
        if text not in self._warned:
            self._warned.add(text)
            self.log.warning(text)


def _candidates(header: Header, points: np.ndarray, s: Selection, keep=slice(None), reason: str | None = None):
    return WaypointCandidates(header=header, points=points[keep], utility=s.utility[keep], pixels=s.pixels[keep],
                              reason=s.reason if reason is None else reason)
