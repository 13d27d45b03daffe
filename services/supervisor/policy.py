"""The supervisor's policy (Algorithm 2): one table of named states and transitions.

The core turns inputs into events (a plan with a pending waypoint is GOAL or FAR_GOAL, a goal that
runs past its time budget is EXPIRED, ...), looks up (state, event) here and runs the action.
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
    REVOKED = "revoked"  # the validator no longer accepts the target waypoint (later scans contradict it)
    NODE_REACHED = "node_reached"  # a relocation node reached, more to go
    PATH_DONE = "path_done"  # the last relocation node reached
    LOOK = "look"  # waiting with no pending waypoint for look_around_after_s, turns left to try
    REVISIT = "revisit"  # no turns left here, and a traversed place has not been looked around from
    IDLE_TIMEOUT = "idle_timeout"  # waiting with no pending waypoint for completion_idle_s, nothing to revisit
    TABOO_STANDS = "taboo_stands"  # as IDLE_TIMEOUT, but taboo regions stand that were never lifted


class Action(StrEnum):
    SEND_GOAL = "send_goal"  # drive to the target waypoint
    START_RELOCATION = "start_relocation"  # the first node of the relocation path
    SEND_NEXT_NODE = "send_next_node"
    ABORT_RELOCATION = "abort_relocation"  # a leg failed: forget its edge, drive to the target directly
    MARK_VISITED = "mark_visited"
    MARK_FAILED = "mark_failed"  # cancel, make the target taboo
    DROP_TARGET = "drop_target"  # cancel, no taboo: the place was never a goal
    SEND_LOOK = "send_look"  # turn in place
    END_LOOK = "end_look"
    ABORT_LOOK = "abort_look"  # cancel the turn, which still counts
    START_REVISIT = "start_revisit"
    END_REVISIT = "end_revisit"  # the place counts as looked around from, reached or not
    FAIL_REVISIT = "fail_revisit"  # forget the failed leg's edge
    ABORT_REVISIT = "abort_revisit"  # cancel, forget the leg's edge
    LIFT_TABOO = "lift_taboo"  # drop those regions and look around again
    DECLARE_COMPLETE = "declare_complete"


S, E, A = State, Event, Action
TRANSITIONS: dict[tuple[State, Event], tuple[State, Action]] = {
    (S.STARTING, E.GOAL): (S.NAVIGATING, A.SEND_GOAL),
    (S.STARTING, E.FAR_GOAL): (S.RELOCATING, A.START_RELOCATION),
    (S.WAITING, E.GOAL): (S.NAVIGATING, A.SEND_GOAL),
    (S.WAITING, E.FAR_GOAL): (S.RELOCATING, A.START_RELOCATION),
    (S.WAITING, E.LOOK): (S.LOOKING, A.SEND_LOOK),
    (S.WAITING, E.REVISIT): (S.REVISITING, A.START_REVISIT),
    (S.WAITING, E.IDLE_TIMEOUT): (S.COMPLETE, A.DECLARE_COMPLETE),
    (S.WAITING, E.TABOO_STANDS): (S.WAITING, A.LIFT_TABOO),
    (S.LOOKING, E.REACHED): (S.WAITING, A.END_LOOK),
    (S.LOOKING, E.FAILED): (S.WAITING, A.END_LOOK),
    (S.LOOKING, E.EXPIRED): (S.WAITING, A.ABORT_LOOK),
    (S.NAVIGATING, E.REACHED): (S.WAITING, A.MARK_VISITED),
    (S.NAVIGATING, E.FAILED): (S.WAITING, A.MARK_FAILED),
    (S.NAVIGATING, E.EXPIRED): (S.WAITING, A.MARK_FAILED),
    (S.NAVIGATING, E.REVOKED): (S.WAITING, A.DROP_TARGET),
    (S.RELOCATING, E.NODE_REACHED): (S.RELOCATING, A.SEND_NEXT_NODE),
    (S.RELOCATING, E.PATH_DONE): (S.NAVIGATING, A.SEND_GOAL),
    (S.RELOCATING, E.FAILED): (S.NAVIGATING, A.ABORT_RELOCATION),
    (S.RELOCATING, E.EXPIRED): (S.NAVIGATING, A.ABORT_RELOCATION),
    (S.RELOCATING, E.REVOKED): (S.WAITING, A.DROP_TARGET),
    (S.REVISITING, E.NODE_REACHED): (S.REVISITING, A.SEND_NEXT_NODE),
    (S.REVISITING, E.PATH_DONE): (S.WAITING, A.END_REVISIT),
    (S.REVISITING, E.FAILED): (S.WAITING, A.FAIL_REVISIT),
    (S.REVISITING, E.EXPIRED): (S.WAITING, A.ABORT_REVISIT),
    (S.REVISITING, E.GOAL): (S.NAVIGATING, A.SEND_GOAL),  # a waypoint seen on the way: the nav preempts
    (S.REVISITING, E.FAR_GOAL): (S.RELOCATING, A.START_RELOCATION),
    (S.COMPLETE, E.GOAL): (S.NAVIGATING, A.SEND_GOAL),
    (S.COMPLETE, E.FAR_GOAL): (S.RELOCATING, A.START_RELOCATION),
}


def transition(state: State, event: Event) -> tuple[State, Action] | None:
    return TRANSITIONS.get((state, event))
