"""Watches a mission on the bus: progress, metrics over time, trajectory, taboo, explored, graph.

It trusts no message: one it cannot use (a taboo list whose arrays disagree, a non-finite pose, an
edge to no node) is dropped and counted (``dropped.malformed.<topic>``, logged the 1st, 10th,
100th... time), and the mission goes on; what it records is safe to draw in the results.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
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
from schemas.keys import (
    DIAGNOSTICS,
    EXPLORED,
    METRICS,
    PLAN,
    POSE_GT,
    PROGRESS,
    RELOCATION_GRAPH,
    TABOO,
    Topic,
)
from sge.bus import Bus
from sge.bus.base import worth_logging

log = logging.getLogger("sge.mission")
MALFORMED = "dropped.malformed."


class Malformed(ValueError):
    """A message that decoded but cannot be used."""


def _finite(*values) -> None:
    if not all(np.all(np.isfinite(v)) for v in values):
        raise Malformed("non-finite values")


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
        self.counters = bus.counters
        self._step = trajectory_step
        for topic, handler in (
            (PROGRESS, self.on_progress), (METRICS, self.on_metrics), (POSE_GT, self.on_pose), (TABOO, self.on_taboo),
            (EXPLORED, self.on_explored), (RELOCATION_GRAPH, self.on_graph), (PLAN, self.on_plan),
            (DIAGNOSTICS, self.on_diagnostics),
        ):  # fmt: skip
            bus.subscribe(topic, self._guarded(topic, handler))

    def _guarded(self, topic: Topic, handler: Callable) -> Callable:
        def handle(msg) -> None:
            # What a malformed message can raise in a handler; it must not end the mission (nor its results).
            try:
                handler(msg)
            except (ValueError, TypeError, IndexError, KeyError, AttributeError) as e:
                counter = MALFORMED + topic.path
                self.counters[counter] += 1
                if worth_logging(self.counters[counter]):
                    log.warning("monitor dropped a message on %s: %s [%s #%d]", topic.path, e, counter,
                                self.counters[counter])

        return handle

    @property
    def dropped(self) -> dict[str, int]:
        """Messages dropped so far, per counter: the monitor's malformed ones and its bus's undecodable ones."""
        return {k: n for k, n in self.counters.items() if k.startswith("dropped.") and n}

    @property
    def complete(self) -> bool:
        return self.record.progress.complete

    def on_progress(self, msg: MissionProgress) -> None:
        self.record.progress = msg

    def on_metrics(self, msg: SimMetrics) -> None:
        _finite(msg.stamp, msg.explored_volume, msg.distance, msg.coverage)
        self.record.metrics = msg
        self.record.sim_time = max(self.record.sim_time, msg.stamp)
        self.record.metrics_series.append((msg.stamp, msg.explored_volume, msg.distance))

    def on_pose(self, msg: PoseStamped) -> None:
        p = msg.pose.position
        _finite(msg.stamp, p.x, p.y, p.z)
        self.record.sim_time = max(self.record.sim_time, msg.stamp)
        traj = self.record.trajectory
        if not traj or np.hypot(p.x - traj[-1][1], p.y - traj[-1][2]) >= self._step:
            traj.append((msg.stamp, p.x, p.y, p.z))

    def on_taboo(self, msg: TabooList) -> None:
        if len(msg.centres) != len(msg.half_sizes):
            raise Malformed(f"{len(msg.centres)} centres but {len(msg.half_sizes)} half sizes")
        _finite(msg.centres, msg.half_sizes)
        for c, h in zip(msg.centres, msg.half_sizes, strict=True):
            self.record.taboo_seen[tuple(np.round(c, 2))] = np.array([*c, h])

    def on_explored(self, msg: ExploredUpdate) -> None:
        _finite(msg.voxel_size)
        if msg.full:
            self.record.explored = set()
        self.record.explored_voxel = msg.voxel_size
        self.record.explored.update(map(tuple, msg.voxels.tolist()))

    def on_graph(self, msg: RelocationGraph) -> None:
        _finite(msg.nodes)
        if len(msg.edges) and (msg.edges.min() < 0 or msg.edges.max() >= len(msg.nodes)):
            raise Malformed(f"an edge names a node outside 0..{len(msg.nodes) - 1}")
        self.record.graph = msg

    def on_plan(self, msg: Plan) -> None:
        self.record.plans += 1
        self.record.plan_sizes.append(len(msg.ids))

    def on_diagnostics(self, msg: Diagnostics) -> None:
        self.record.diagnostics[msg.service] = msg
