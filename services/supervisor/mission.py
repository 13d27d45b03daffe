"""Everything the supervisor's mission mutates, in one place: what a restart restores (``snapshot``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from schemas import Header, MissionProgress, NavGoal, Vector3
from services.supervisor.config import SupervisorConfig
from services.supervisor.explored import ExploredRegion
from services.supervisor.goals import ActiveGoal, Point, Target
from services.supervisor.policy import State
from services.supervisor.relocation import TraversedGraph
from services.supervisor.taboo import TabooStore


@dataclass(kw_only=True, eq=False)
class MissionState:
    """Field order is the state file's key order; each field's type picks how ``snapshot`` converts it."""

    state: State = State.STARTING
    now: float = 0.0  # s, the latest stamp seen
    robot: np.ndarray | None = None
    heading: float | None = None  # rad, from odometry; a look around turns from it
    looks: int = 0  # turns made at this place without finding a waypoint
    looked: list[Point] = field(default_factory=list)  # places a whole look around was made from
    goal_counter: int = 0
    active: ActiveGoal | None = None
    target: Target | None = None
    relocation_path: list[Point] = field(default_factory=list)
    plan: list[Target] = field(default_factory=list)
    finished: set[int] = field(default_factory=set)  # waypoint ids visited or failed
    visited: int = 0
    failed: int = 0
    relocations: int = 0
    waiting_since: float | None = None
    last_full_explored: float = 0.0  # when the whole explored set was last published
    reason: str = ""  # why the mission completed
    taboo: TabooStore = field(default_factory=TabooStore)
    graph: TraversedGraph
    explored: ExploredRegion

    @classmethod
    def start(cls, config: SupervisorConfig) -> MissionState:
        return cls(
            graph=TraversedGraph(config.node_spacing, config.connect_radius),
            explored=ExploredRegion(config.voxel_size, config.explored_radius, config.explored_open_radius,
                                    config.explored_strip_width),
        )

    def pending(self) -> Target | None:
        """The first plan waypoint not visited or failed yet."""
        return next((t for t in self.plan if t.waypoint_id not in self.finished), None)

    def goal_message(self, cancel: bool = False) -> NavGoal:
        goal = self.active
        return NavGoal(header=Header(stamp=self.now), goal_id=goal.goal_id, position=Vector3.of(goal.position),
                       kind=goal.kind, yaw=goal.yaw, cancel=cancel)

    def progress(self) -> MissionProgress:
        complete = self.state is State.COMPLETE
        return MissionProgress(
            header=Header(stamp=self.now),
            state=str(self.state),
            complete=complete,
            reason=self.reason if complete else "",
            waypoints=sum(t.waypoint_id not in self.finished for t in self.plan),
            taboo_regions=len(self.taboo),
            visited=self.visited,
            failed=self.failed,
            relocations=self.relocations,
            explored_voxels=len(self.explored),
        )
