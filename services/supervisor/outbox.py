"""What one input made the supervisor say: the node publishes it, then persists if asked to."""

from __future__ import annotations

from dataclasses import dataclass, field

from schemas import ExploredUpdate, NavGoal, WaypointEvent


@dataclass
class Outbox:
    goals: list[NavGoal] = field(default_factory=list)
    events: list[WaypointEvent] = field(default_factory=list)
    explored: list[ExploredUpdate] = field(default_factory=list)
    taboo_changed: bool = False
    graph_changed: bool = False
    persist_now: bool = False  # the mission's state changed in a way a restart must not lose
