"""What of the supervisor survives a restart, as plain JSON-able data, and how it is restored."""

from __future__ import annotations

from collections import Counter

import numpy as np

from services.supervisor.config import SupervisorConfig
from services.supervisor.core import Supervisor
from services.supervisor.explored import ExploredRegion
from services.supervisor.goals import ActiveGoal, Target, goal_from_state, goal_to_state
from services.supervisor.policy import State
from services.supervisor.relocation import TraversedGraph
from services.supervisor.taboo import TabooStore


def to_state(sup: Supervisor) -> dict:
    return {**small_state(sup), "explored": sup.explored.to_state()}


def to_state_parts(sup: Supervisor) -> tuple[dict, dict[str, str]]:
    """``to_state`` for the file: the explored set (the bulk of it) comes as its cached JSON text."""
    return small_state(sup), {"explored": sup.explored.state_json()}


def small_state(sup: Supervisor) -> dict:
    return {
        "state": str(sup.state),
        "now": sup.now,
        "robot": None if sup.robot is None else sup.robot.tolist(),
        "heading": sup.heading,
        "looks": sup.looks,
        "looked": [list(p) for p in sup.looked],
        "goal_counter": sup.goal_counter,
        "active": goal_to_state(sup.active),
        "target": goal_to_state(sup.target),
        "relocation_path": [list(p) for p in sup.relocation_path],
        "plan": [goal_to_state(t) for t in sup.plan],
        "finished": sorted(sup.finished),
        "visited": sup.visited,
        "failed": sup.failed,
        "relocations": sup.relocations,
        "waiting_since": sup.waiting_since,
        "last_full_explored": sup.last_full_explored,
        "reason": sup.reason,
        "taboo": sup.taboo.to_state(),
        "graph": sup.graph.to_state(),
    }


def restore(config: SupervisorConfig, state: dict, counters: Counter | None = None) -> Supervisor:
    sup = Supervisor(config, counters)
    sup.state = State(state["state"])
    sup.now = float(state["now"])
    sup.robot = None if state["robot"] is None else np.asarray(state["robot"], dtype=np.float64)
    sup.heading, sup.looks = state.get("heading"), int(state.get("looks", 0))
    sup.looked = [tuple(p) for p in state.get("looked", [])]
    sup.goal_counter = int(state["goal_counter"])
    sup.active = goal_from_state(ActiveGoal, state["active"])
    sup.target = goal_from_state(Target, state["target"])
    sup.relocation_path = [tuple(p) for p in state["relocation_path"]]
    sup.plan = [goal_from_state(Target, t) for t in state["plan"]]
    sup.finished = set(state["finished"])
    sup.visited, sup.failed, sup.relocations = state["visited"], state["failed"], state["relocations"]
    sup.waiting_since = state["waiting_since"]
    sup.last_full_explored = state["last_full_explored"]
    sup.reason = state["reason"]
    sup.taboo = TabooStore.from_state(state["taboo"])
    sup.explored = ExploredRegion.from_state(state["explored"])
    sup.graph = TraversedGraph.from_state(state["graph"])
    return sup
