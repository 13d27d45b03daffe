"""Messages between the sampler, the Exploration Manager and the navigation stack."""

from __future__ import annotations

from typing import Annotated, ClassVar, Literal

from pydantic import Field, model_validator

from schemas.base import (
    ANY_FINITE,
    MAX_COORDINATE,
    MAX_ENTRIES,
    MAX_STAMP,
    Array,
    Finite,
    Message,
    Name,
    Text,
)
from schemas.geometry import Vector3

MAX_CANDIDATES = 1000  # per frame: the sampler's m is at most this
MAX_HAZARD_POINTS = 100_000  # one per hazard cell in view: many times a frame's ground cells within depth range
MAX_WAYPOINTS = 1000  # a validated batch is some of the candidates; a plan is the planner's goal list (max_nodes)
MAX_TABOO_REGIONS = 10_000  # one per failed goal still banned; a mission fails tens
MAX_EXPLORED_VOXELS = 1_000_000  # the whole set: about ten voxels a metre driven, so a path of a hundred km
MAX_GRAPH_NODES = 100_000  # one per node spacing of new ground: a path of a couple of hundred km
MAX_GRAPH_EDGES = 10 * MAX_GRAPH_NODES  # a node joins only its few neighbours within the connect radius
Distance = Annotated[float, Field(ge=0, le=MAX_COORDINATE)]  # m, along a path on the site


class WaypointCandidates(Message):
    """Pixels sampled from one frame (``header.stamp`` is the frame's) and their world points."""

    SCHEMA: ClassVar[str] = "sge.WaypointCandidates"
    points: Array("float64", 2, 3, max_len=MAX_CANDIDATES, max_abs=MAX_COORDINATE)
    utility: Array("float32", 1, max_len=MAX_CANDIDATES)
    pixels: Array("int32", 2, 2, max_len=MAX_CANDIDATES)  # (u, v)
    reason: Text = ""  # why the set is empty, when it is


class HazardPoints(Message):
    """World points on flat hazards seen in one frame (mud, water: free ground to LiDAR), one per
    ``cell``-sized square; the navigation stack keeps out of their cells."""

    SCHEMA: ClassVar[str] = "sge.HazardPoints"
    points: Array("float64", 2, 3, max_len=MAX_HAZARD_POINTS, max_abs=MAX_COORDINATE)
    cell: float = Field(gt=0, le=MAX_COORDINATE)


class ValidatedWaypoints(Message):
    SCHEMA: ClassVar[str] = "sge.ValidatedWaypoints"
    points: Array("float64", 2, 3, max_len=MAX_WAYPOINTS, max_abs=MAX_COORDINATE)
    utility: Array("float32", 1, max_len=MAX_WAYPOINTS)
    rejected: dict[Name, int] = Field(default_factory=dict, max_length=MAX_ENTRIES)  # reason -> count in the batch


class RevokedWaypoints(Message):
    """Planned waypoints the validator no longer accepts: scans seen since it accepted them (often from
    the camera alone, beyond the LiDAR's reach) contradict them; the planner drops them, the
    supervisor gives up driving to one."""

    SCHEMA: ClassVar[str] = "sge.RevokedWaypoints"
    ids: Array("int64", 1, max_len=MAX_WAYPOINTS)
    points: Array("float64", 2, 3, max_len=MAX_WAYPOINTS, max_abs=MAX_COORDINATE)
    reason: Name


class Plan(Message):
    """The goal list in visiting order; ``source_stamps`` are the stamps of the frames each came from."""

    SCHEMA: ClassVar[str] = "sge.Plan"
    ids: Array("int64", 1, max_len=MAX_WAYPOINTS)
    points: Array("float64", 2, 3, max_len=MAX_WAYPOINTS, max_abs=MAX_COORDINATE)
    source_stamps: Array("float64", 1, max_len=MAX_WAYPOINTS, max_abs=MAX_STAMP)
    cost: float = 0.0
    solve_ms: float = 0.0


GoalKind = Literal["explore", "relocate", "look"]  # look: turn in place to face ``yaw``, position unused


class NavGoal(Message):
    SCHEMA: ClassVar[str] = "sge.NavGoal"
    goal_id: int = Field(ge=0)
    position: Vector3
    kind: GoalKind = "explore"
    yaw: Finite | None = None  # rad in the world frame, the heading a "look" goal turns to
    cancel: bool = False


NavState = Literal["idle", "active", "reached", "failed"]


class NavStatus(Message):
    SCHEMA: ClassVar[str] = "sge.NavStatus"
    goal_id: int = -1
    state: NavState = "idle"
    reason: Text = ""
    path_length: Distance = 0.0  # planned path length of the active goal
    distance_remaining: Distance = 0.0


class WaypointEvent(Message):
    """The supervisor's verdict on a planned waypoint."""

    SCHEMA: ClassVar[str] = "sge.WaypointEvent"
    waypoint_id: int
    position: Vector3
    outcome: Literal["visited", "failed"]


class TabooList(Message):
    """Axis-aligned cubes the robot must avoid until ``expires`` (message time)."""

    SCHEMA: ClassVar[str] = "sge.TabooList"
    centres: Array("float64", 2, 3, max_len=MAX_TABOO_REGIONS, max_abs=MAX_COORDINATE)
    half_sizes: Array("float64", 1, max_len=MAX_TABOO_REGIONS, max_abs=MAX_COORDINATE)
    # finite only: the paper's ban grows with the square of a goal's time, past any clock's range
    expires: Array("float64", 1, max_len=MAX_TABOO_REGIONS, max_abs=ANY_FINITE)


class ExploredUpdate(Message):
    """Voxels newly marked explored (integer indices at ``voxel_size``); ``full`` when it is the whole set."""

    SCHEMA: ClassVar[str] = "sge.ExploredUpdate"
    voxel_size: float = Field(gt=0, le=MAX_COORDINATE)
    voxels: Array("int32", 2, 3, max_len=MAX_EXPLORED_VOXELS)
    full: bool = False
    total: int = 0


class RelocationGraph(Message):
    SCHEMA: ClassVar[str] = "sge.RelocationGraph"
    nodes: Array("float64", 2, 3, max_len=MAX_GRAPH_NODES, max_abs=MAX_COORDINATE)
    edges: Array("int32", 2, 2, max_len=MAX_GRAPH_EDGES)  # node index pairs

    @model_validator(mode="after")
    def _edges_join_nodes(self) -> RelocationGraph:
        if self.edges.size and not (self.edges.min() >= 0 and self.edges.max() < len(self.nodes)):
            raise ValueError(f"edges must be indices of the {len(self.nodes)} nodes")
        return self


class MissionProgress(Message):
    SCHEMA: ClassVar[str] = "sge.MissionProgress"
    state: Name = "starting"
    complete: bool = False
    reason: Text = ""
    waypoints: int = 0
    taboo_regions: int = 0
    visited: int = 0
    failed: int = 0
    relocations: int = 0
    explored_voxels: int = 0
