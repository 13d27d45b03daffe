"""The supervisor's policy (Algorithm 2): one table of named states and transitions.

The core turns inputs into events (a plan with a pending waypoint is GOAL or FAR_GOAL, a goal that
runs past its time budget is EXPIRED, ...), looks up (state, event) here and runs the named action.
A pair that is not in the table is ignored: e.g. a new plan while navigating does not interrupt the
current goal, and exploration pauses while relocating.
"""

from __future__ import annotations

from enum import StrEnum


class State(StrEnum):
    STARTING = "starting"  # no goal sent yet: the mission has not started, it cannot complete
    WAITING = "waiting"  # no goal; the next plan with a pending waypoint is sent
    NAVIGATING = "navigating"  # an exploration goal is active
    RELOCATING = "relocating"  # driving the relocation path node by node, exploration paused
    LOOKING = "looking"  # turning in place to let the forward camera see another direction
    REVISITING = "revisiting"  # driving the graph to a traversed place not looked around from yet
    COMPLETE = "complete"  # no valid waypoint, nothing left to look at or revisit; a later plan resumes


class Event(StrEnum):
    GOAL = "goal"  # the plan has a pending waypoint within relocation_distance (or no path to it)
    FAR_GOAL = "far_goal"  # the plan's pending waypoint is far and the graph has a path towards it
    REACHED = "reached"  # nav reports reached, or ||w - p|| < tau
    FAILED = "failed"  # nav reports failure
    EXPIRED = "expired"  # past expiry_factor times the estimated traverse time
    NODE_REACHED = "node_reached"  # a relocation node reached, more to go
    PATH_DONE = "path_done"  # the last relocation node reached
    LOOK = "look"  # waiting with no pending waypoint for look_around_after_s, turns left to try
    REVISIT = "revisit"  # no turns left here, and a traversed place has not been looked around from
    IDLE_TIMEOUT = "idle_timeout"  # waiting with no pending waypoint for completion_idle_s, nothing to revisit


S, E = State, Event
TRANSITIONS: dict[tuple[State, Event], tuple[State, str]] = {
    (S.STARTING, E.GOAL): (S.NAVIGATING, "send_goal"),
    (S.STARTING, E.FAR_GOAL): (S.RELOCATING, "start_relocation"),
    (S.WAITING, E.GOAL): (S.NAVIGATING, "send_goal"),
    (S.WAITING, E.FAR_GOAL): (S.RELOCATING, "start_relocation"),
    (S.WAITING, E.LOOK): (S.LOOKING, "send_look"),
    (S.WAITING, E.REVISIT): (S.REVISITING, "start_revisit"),
    (S.WAITING, E.IDLE_TIMEOUT): (S.COMPLETE, "declare_complete"),
    (S.LOOKING, E.REACHED): (S.WAITING, "end_look"),
    (S.LOOKING, E.FAILED): (S.WAITING, "end_look"),
    (S.LOOKING, E.EXPIRED): (S.WAITING, "abort_look"),
    (S.NAVIGATING, E.REACHED): (S.WAITING, "mark_visited"),
    (S.NAVIGATING, E.FAILED): (S.WAITING, "mark_failed"),
    (S.NAVIGATING, E.EXPIRED): (S.WAITING, "mark_failed"),
    (S.RELOCATING, E.NODE_REACHED): (S.RELOCATING, "send_next_node"),
    (S.RELOCATING, E.PATH_DONE): (S.NAVIGATING, "send_goal"),
    (S.RELOCATING, E.FAILED): (S.NAVIGATING, "abort_relocation"),
    (S.RELOCATING, E.EXPIRED): (S.NAVIGATING, "abort_relocation"),
    (S.REVISITING, E.NODE_REACHED): (S.REVISITING, "send_next_node"),
    (S.REVISITING, E.PATH_DONE): (S.WAITING, "end_revisit"),
    (S.REVISITING, E.FAILED): (S.WAITING, "fail_revisit"),
    (S.REVISITING, E.EXPIRED): (S.WAITING, "abort_revisit"),
    (S.REVISITING, E.GOAL): (S.NAVIGATING, "send_goal"),  # a waypoint seen on the way: the nav preempts
    (S.REVISITING, E.FAR_GOAL): (S.RELOCATING, "start_relocation"),
    (S.COMPLETE, E.GOAL): (S.NAVIGATING, "send_goal"),
    (S.COMPLETE, E.FAR_GOAL): (S.RELOCATING, "start_relocation"),
}


def transition(state: State, event: Event) -> tuple[State, str] | None:
    return TRANSITIONS.get((state, event))
