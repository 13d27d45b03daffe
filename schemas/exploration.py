"""Messages between the sampler, the Exploration Manager and the navigation stack."""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field

from schemas.base import Array, Message
from schemas.geometry import Vector3


class WaypointCandidates(Message):
    """Pixels sampled from one frame (``header.stamp`` is the frame's) and their world points."""

    SCHEMA: ClassVar[str] = "sge.WaypointCandidates"
    points: Array("float64", 2, 3)
    utility: Array("float32", 1)
    pixels: Array("int32", 2, 2)  # (u, v)
    reason: str = ""  # why the set is empty, when it is


class HazardPoints(Message):
    """World points on flat hazards seen in one frame (mud, water: free ground to LiDAR), one per
    ``cell``-sized square; the navigation stack keeps out of their cells."""

    SCHEMA: ClassVar[str] = "sge.HazardPoints"
    points: Array("float64", 2, 3)
    cell: float = Field(gt=0)


class ValidatedWaypoints(Message):
    SCHEMA: ClassVar[str] = "sge.ValidatedWaypoints"
    points: Array("float64", 2, 3)
    utility: Array("float32", 1)
    rejected: dict[str, int] = Field(default_factory=dict)  # reason -> count in this batch


class Plan(Message):
    """The goal list in visiting order; ``source_stamps`` are the stamps of the frames each came from."""

    SCHEMA: ClassVar[str] = "sge.Plan"
    ids: Array("int64", 1)
    points: Array("float64", 2, 3)
    source_stamps: Array("float64", 1)
    cost: float = 0.0
    solve_ms: float = 0.0


GoalKind = Literal["explore", "relocate", "look"]  # look: turn in place to face ``yaw``, position unused


class NavGoal(Message):
    SCHEMA: ClassVar[str] = "sge.NavGoal"
    goal_id: int = Field(ge=0)
    position: Vector3
    kind: GoalKind = "explore"
    yaw: float | None = None  # rad in the world frame, the heading a "look" goal turns to
    cancel: bool = False


NavState = Literal["idle", "active", "reached", "failed"]


class NavStatus(Message):
    SCHEMA: ClassVar[str] = "sge.NavStatus"
    goal_id: int = -1
    state: NavState = "idle"
    reason: str = ""
    path_length: float = 0.0  # planned path length of the active goal (m)
    distance_remaining: float = 0.0


class WaypointEvent(Message):
    """The supervisor's verdict on a planned waypoint."""

    SCHEMA: ClassVar[str] = "sge.WaypointEvent"
    waypoint_id: int
    position: Vector3
    outcome: Literal["visited", "failed"]


class TabooList(Message):
    """Axis-aligned cubes the robot must avoid until ``expires`` (message time)."""

    SCHEMA: ClassVar[str] = "sge.TabooList"
    centres: Array("float64", 2, 3)
    half_sizes: Array("float64", 1)
    expires: Array("float64", 1)


class ExploredUpdate(Message):
    """Voxels newly marked explored (integer indices at ``voxel_size``); ``full`` when it is the whole set."""

    SCHEMA: ClassVar[str] = "sge.ExploredUpdate"
    voxel_size: float = Field(gt=0)
    voxels: Array("int32", 2, 3)
    full: bool = False
    total: int = 0


class RelocationGraph(Message):
    SCHEMA: ClassVar[str] = "sge.RelocationGraph"
    nodes: Array("float64", 2, 3)
    edges: Array("int32", 2, 2)


class MissionProgress(Message):
    SCHEMA: ClassVar[str] = "sge.MissionProgress"
    state: str = "starting"
    complete: bool = False
    reason: str = ""
    waypoints: int = 0
    taboo_regions: int = 0
    visited: int = 0
    failed: int = 0
    relocations: int = 0
    explored_voxels: int = 0
