"""Watches a mission on the bus: progress, metrics over time, trajectory, taboo, explored, graph."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from schemas import (
    Diagnostics,
    ExploredUpdate,
    MissionProgress,
    Plan,
    PoseStamped,
    RelocationGraph,
    SimMetrics,
    TabooList,
)
from schemas.keys import DIAGNOSTICS, EXPLORED, METRICS, PLAN, POSE_GT, PROGRESS, RELOCATION_GRAPH, TABOO
from sge.bus import Bus


@dataclass
class MissionRecord:
    progress: MissionProgress = field(default_factory=MissionProgress)
    metrics: SimMetrics = field(default_factory=SimMetrics)
    metrics_series: list[tuple[float, float, float]] = field(default_factory=list)  # t, volume, distance
    trajectory: list[tuple[float, float, float, float]] = field(default_factory=list)  # t, x, y, z
    taboo_seen: dict[tuple, np.ndarray] = field(default_factory=dict)
    explored: set[tuple[int, int, int]] = field(default_factory=set)
    explored_voxel: float = 1.0
    graph: RelocationGraph | None = None
    plans: int = 0
    plan_sizes: list[int] = field(default_factory=list)
    diagnostics: dict[str, Diagnostics] = field(default_factory=dict)
    sim_time: float = 0.0


class Monitor:
    """Subscribes to what a person (or the results folder) needs; never publishes."""

    def __init__(self, bus: Bus, trajectory_step: float = 0.5):
        self.record = MissionRecord()
        self._step = trajectory_step
        bus.subscribe(PROGRESS, self.on_progress)
        bus.subscribe(METRICS, self.on_metrics)
        bus.subscribe(POSE_GT, self.on_pose)
        bus.subscribe(TABOO, self.on_taboo)
        bus.subscribe(EXPLORED, self.on_explored)
        bus.subscribe(RELOCATION_GRAPH, self.on_graph)
        bus.subscribe(PLAN, self.on_plan)
        bus.subscribe(DIAGNOSTICS, self.on_diagnostics)

    @property
    def complete(self) -> bool:
        return self.record.progress.complete

    def on_progress(self, msg: MissionProgress) -> None:
        self.record.progress = msg

    def on_metrics(self, msg: SimMetrics) -> None:
        self.record.metrics = msg
        self.record.sim_time = max(self.record.sim_time, msg.stamp)
        self.record.metrics_series.append((msg.stamp, msg.explored_volume, msg.distance))

    def on_pose(self, msg: PoseStamped) -> None:
        self.record.sim_time = max(self.record.sim_time, msg.stamp)
        p = msg.pose.position
        traj = self.record.trajectory
        if not traj or np.hypot(p.x - traj[-1][1], p.y - traj[-1][2]) >= self._step:
            traj.append((msg.stamp, p.x, p.y, p.z))

    def on_taboo(self, msg: TabooList) -> None:
        for c, h in zip(msg.centres, msg.half_sizes, strict=True):
            self.record.taboo_seen[tuple(np.round(c, 2))] = np.array([*c, h])

    def on_explored(self, msg: ExploredUpdate) -> None:
        if msg.full:
            self.record.explored = set()
        self.record.explored_voxel = msg.voxel_size
        self.record.explored.update(map(tuple, msg.voxels.tolist()))

    def on_graph(self, msg: RelocationGraph) -> None:
        self.record.graph = msg

    def on_plan(self, msg: Plan) -> None:
        self.record.plans += 1
        self.record.plan_sizes.append(len(msg.ids))

    def on_diagnostics(self, msg: Diagnostics) -> None:
        self.record.diagnostics[msg.service] = msg
