"""Waypoint validation (paper §III-B, optimisation loop): boundary, traversability, taboo, explored.

Each candidate goes through the checks in that order and is rejected by the first one it fails;
the reason is kept per candidate and counted per batch.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from schemas import (
    ExploredUpdate,
    Header,
    Plan,
    PointCloud,
    RevokedWaypoints,
    TabooList,
    ValidatedWaypoints,
    WaypointCandidates,
)
from schemas.regions import ExploredVoxels, TabooRegions
from services.validator.boundary import Boundary
from services.validator.config import ValidatorConfig
from services.validator.traversability import OFF_GROUND, TraversabilityMap

INVALID, BOUNDARY, TABOO, EXPLORED = "invalid", "boundary", "taboo", "explored"


class ValidatorError(Exception):
    """Base of the validator's failures; the node maps each to a counter."""

    reason = "error"


class MalformedCandidates(ValidatorError):
    reason = "malformed_candidates"


class MalformedTaboo(ValidatorError):
    reason = "malformed_taboo"


class MalformedPlan(ValidatorError):
    reason = "malformed_plan"


class NoRobotPose(ValidatorError):
    reason = "no_robot_pose"


@dataclass
class Verdict:
    reasons: np.ndarray  # per candidate, "" = valid

    @property
    def valid(self) -> np.ndarray:
        return self.reasons == ""

    @property
    def rejected(self) -> dict[str, int]:
        return dict(Counter(r for r in self.reasons.tolist() if r))


class Validator:
    def __init__(self, config: ValidatorConfig):
        self.config = config
        self.boundary = Boundary(config.boundary)
        self.traversability = TraversabilityMap(config.traversability)
        self.taboo = TabooRegions()
        self.explored = ExploredVoxels()
        self.robot: np.ndarray | None = None
        self.plan = Plan(header=Header(), ids=np.zeros(0, np.int64), points=np.zeros((0, 3)),
                         source_stamps=np.zeros(0))
        self.revoked: set[int] = set()  # ids of the current plan revoked already
        self._next_recheck = float("-inf")

    def reconfigure(self, config: ValidatorConfig) -> None:
        """Checks follow the new config; the height grid restarts only when its geometry changed."""
        if config.traversability != self.config.traversability:
            self.traversability = TraversabilityMap(config.traversability)
        self.boundary = Boundary(config.boundary)
        self.config = config

    def set_robot(self, position: np.ndarray) -> None:
        if np.all(np.isfinite(position)):
            self.robot = np.asarray(position, dtype=np.float64)

    def add_scan(self, scan: PointCloud) -> int:
        robot = self.robot
        if robot is None and scan.sensor_pose is not None:
            robot = scan.sensor_pose.position.array()
        if robot is None:
            raise NoRobotPose("registered scan before any odometry or sensor pose")
        return self.traversability.insert(scan.xyz, robot)

    def set_plan(self, plan: Plan) -> None:
        if len(plan.ids) != len(plan.points):
            raise MalformedPlan(f"{len(plan.ids)} ids but {len(plan.points)} points")
        self.plan = plan
        self.revoked &= set(plan.ids.tolist())

    def recheck_plan(self, now: float) -> RevokedWaypoints | None:
        """The plan's waypoints that the height grid now places above the ground by another level, once
        each; None when none."""
        cfg = self.config
        if not (cfg.recheck_plan and cfg.traversability.enabled) or now < self._next_recheck:
            return None
        self._next_recheck = now + cfg.recheck_period_s
        fresh = ~np.isin(self.plan.ids, list(self.revoked))
        ids, points = self.plan.ids[fresh], self.plan.points[fresh]
        off = self.traversability.above_ground(points, cfg.recheck_tolerance_m)
        if not off.any():
            return None
        self.revoked.update(ids[off].tolist())
        return RevokedWaypoints(header=Header(stamp=now, frame_id=self.plan.header.frame_id), ids=ids[off],
                                points=points[off], reason=OFF_GROUND)

    def set_taboo(self, msg: TabooList) -> None:
        try:
            self.taboo.replace(msg.centres, msg.half_sizes, msg.expires)
        except ValueError as e:
            raise MalformedTaboo(str(e)) from e

    def add_explored(self, msg: ExploredUpdate) -> None:
        self.explored.update(msg.voxel_size, msg.voxels, msg.full)

    def check(self, points: np.ndarray, now: float) -> Verdict:
        reasons = np.full(len(points), "", dtype=object)
        pending = np.all(np.isfinite(points), axis=1)
        reasons[~pending] = INVALID
        checks = (
            lambda p: _label(~self.boundary.inside(p), BOUNDARY),
            self._untraversable,
            lambda p: _label(self.taboo.contains(p, now, self.config.taboo_radius), TABOO),
            lambda p: _label(self.explored.contains(p, self.config.explored_z_tolerance), EXPLORED),
        )
        for failures in checks:
            idx = np.flatnonzero(pending)
            if len(idx) == 0:
                break
            found = failures(points[idx])
            failed = found != ""
            reasons[idx[failed]] = found[failed]
            pending[idx[failed]] = False
        return Verdict(reasons)

    def _untraversable(self, points: np.ndarray) -> np.ndarray:
        if not self.config.traversability.enabled:
            return np.full(len(points), "", dtype=object)
        return self.traversability.classify(points)

    def validate(self, msg: WaypointCandidates) -> tuple[ValidatedWaypoints, Verdict]:
        if len(msg.utility) != len(msg.points):
            raise MalformedCandidates(f"{len(msg.points)} points but {len(msg.utility)} utilities")
        verdict = self.check(msg.points, msg.stamp)
        keep = verdict.valid
        out = ValidatedWaypoints(
            header=Header(stamp=msg.stamp, frame_id=msg.header.frame_id, seq=msg.header.seq),
            points=msg.points[keep],
            utility=msg.utility[keep],
            rejected=verdict.rejected,
        )
        return out, verdict


def _label(failed: np.ndarray, reason: str) -> np.ndarray:
    return np.where(failed, reason, "").astype(object)


def empty_batch(msg: WaypointCandidates, reason: str) -> ValidatedWaypoints:
    """What a malformed batch becomes: nothing valid, every candidate counted under ``reason``."""
    return ValidatedWaypoints(
        header=Header(stamp=msg.stamp, frame_id=msg.header.frame_id, seq=msg.header.seq),
        points=np.zeros((0, 3)),
        utility=np.zeros(0, dtype=np.float32),
        rejected={reason: len(msg.points)} if len(msg.points) else {},
    )
