"""The navigation loop (paper Algorithm 2): inputs become events, the policy table picks the action.

Message time only: ``now`` is the latest stamp seen on odometry, navigation status and scans.
Outgoing messages collect in an ``Outbox`` that the node drains after every input.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from schemas import ExploredUpdate, Header, MissionProgress, NavGoal, NavStatus, Plan, Vector3, WaypointEvent
from schemas.exploration import GoalKind
from services.supervisor.config import SupervisorConfig
from services.supervisor.errors import ClockWentBack, InvalidInput, StaleGoal, UnknownGoal
from services.supervisor.explored import ExploredRegion
from services.supervisor.goals import ActiveGoal, Target, as_tuple, traverse_time
from services.supervisor.idle import IdleBehaviour
from services.supervisor.policy import Event, State, transition
from services.supervisor.relocation import TraversedGraph
from services.supervisor.taboo import TabooStore, taboo_duration

CLOCK_RESET_TOLERANCE_S = 5.0  # stamps this far behind ``now`` mean a new run (a restarted simulator)


@dataclass
class Outbox:
    goals: list[NavGoal] = field(default_factory=list)
    events: list[WaypointEvent] = field(default_factory=list)
    explored: list[ExploredUpdate] = field(default_factory=list)
    taboo_changed: bool = False
    graph_changed: bool = False
    persist_now: bool = False  # the mission's state changed in a way a restart must not lose


class Supervisor(IdleBehaviour):
    def __init__(self, config: SupervisorConfig, counters: Counter | None = None):
        self.config = config
        self.counters = Counter() if counters is None else counters
        self.state = State.STARTING
        self.now = 0.0
        self.robot: np.ndarray | None = None
        self.heading: float | None = None  # rad, from odometry; a look around turns from it
        self.looks = 0  # turns made at this place without finding a waypoint
        self.looked: list[tuple[float, float, float]] = []  # places a whole look around was made from
        self.goal_counter = 0
        self.active: ActiveGoal | None = None
        self.target: Target | None = None
        self.relocation_path: list[tuple[float, float, float]] = []
        self.plan: list[Target] = []
        self.finished: set[int] = set()
        self.visited = self.failed = self.relocations = 0
        self.waiting_since: float | None = None
        self.last_full_explored = 0.0
        self.reason = ""
        self.taboo = TabooStore()
        self.explored = ExploredRegion(config.voxel_size, config.explored_radius)
        self.graph = TraversedGraph(config.node_spacing, config.connect_radius)
        self.out = Outbox()

    def reconfigure(self, config: SupervisorConfig) -> None:
        """Thresholds apply from now on; a new voxel size restarts the explored set (announced in full)."""
        if config.voxel_size != self.explored.voxel_size:
            self.explored = ExploredRegion(config.voxel_size, config.explored_radius)
            self.out.explored.append(self.explored.full_update(self.now))
        self.explored.radius = config.explored_radius
        self.graph.node_spacing, self.graph.connect_radius = config.node_spacing, config.connect_radius
        self.config = config
        self.out.persist_now = True

    def take(self) -> Outbox:
        out, self.out = self.out, Outbox()
        return out

    def advance(self, stamp: float) -> None:
        if not np.isfinite(stamp):
            raise InvalidInput(f"non-finite stamp {stamp}")
        if stamp < self.now - CLOCK_RESET_TOLERANCE_S:
            raise ClockWentBack(f"stamp {stamp:.3f} is {self.now - stamp:.1f} s behind the mission clock")
        self.now = max(self.now, stamp)

    def observe_odom(self, stamp: float, position: np.ndarray, yaw: float | None = None) -> None:
        if not np.all(np.isfinite(position)) or (yaw is not None and not np.isfinite(yaw)):
            raise InvalidInput(f"non-finite robot pose {position}, yaw {yaw}")
        self.advance(stamp)
        self.robot = np.asarray(position, dtype=np.float64)
        self.heading = self.heading if yaw is None else float(yaw)
        if self.graph.update(self.robot):
            self.out.graph_changed = self.out.persist_now = True
        self.step()

    def observe_scan(self, stamp: float, points: np.ndarray, sensor: np.ndarray | None) -> None:
        self.advance(stamp)
        centre = self.robot if self.robot is not None else sensor
        if centre is None:
            raise InvalidInput("registered scan before any robot position")
        skipped = self.explored.skipped
        fresh = self.explored.add_scan(np.asarray(points), centre)
        if self.explored.skipped > skipped:
            self.counters["explored_out_of_range"] += self.explored.skipped - skipped
        if len(fresh):
            self.out.explored.append(self.explored.update(fresh, self.now))
        if self.now - self.last_full_explored >= self.config.explored_full_period_s:
            self.out.explored.append(self.explored.full_update(self.now))
            self.last_full_explored = self.now
        self.step()

    def observe_plan(self, plan: Plan) -> None:
        if not (len(plan.ids) == len(plan.points) == len(plan.source_stamps)):
            raise InvalidInput(f"plan lengths differ: {len(plan.ids)} ids, {len(plan.points)} points")
        finite = np.all(np.isfinite(plan.points), axis=1)
        self.counters["plan_points_invalid"] += int((~finite).sum())
        self.plan = [Target(int(i), as_tuple(p)) for i, p, ok in zip(plan.ids, plan.points, finite, strict=True) if ok]
        self.counters["plans_empty" if not self.plan else "plans"] += 1
        self.offer_next()

    def observe_nav_status(self, status: NavStatus) -> None:
        self.advance(status.stamp)
        goal = self.active
        if goal is None or status.goal_id != goal.goal_id:
            self.step()  # its stamp still moves the clock
            issued_before = status.goal_id <= self.goal_counter
            raise (StaleGoal if issued_before else UnknownGoal)(
                f"status {status.state!r} for goal {status.goal_id}, active {goal and goal.goal_id}"
            )
        if status.distance_remaining > 0:
            goal.distance_remaining = status.distance_remaining
        if status.path_length > 0 and not goal.path_reported:
            cfg = self.config
            goal.t_planned = traverse_time(status.path_length, cfg.nominal_speed, cfg.min_traverse_s)
            goal.path_reported = self.out.persist_now = True
        if status.state == "reached":
            self.fire(self._reached_event())
        elif status.state == "failed":
            self.fire(Event.FAILED)
        self.step()

    def step(self) -> None:
        """The checks of every loop: reached by distance, expiry, taboo timers, completion."""
        if self.taboo.prune(self.now):
            self.out.taboo_changed = self.out.persist_now = True
        goal = self.active
        if goal is not None:
            near = self.robot is not None and np.linalg.norm(goal.array() - self.robot) < self.config.reach_tolerance
            if near and goal.kind != "look":
                self.fire(self._reached_event())
            elif goal.expired(self.now, self.config.expiry_factor):
                self.fire(Event.EXPIRED)
        if self.state is State.WAITING:
            self._when_idle(self.now - self.waiting_since)

    def offer_next(self) -> None:
        """In a state that takes a new goal, commit to the first pending plan waypoint."""
        if self.state not in (State.STARTING, State.WAITING, State.REVISITING, State.COMPLETE):
            return
        pending = next((t for t in self.plan if t.waypoint_id not in self.finished), None)
        if pending is None:
            return
        if self.robot is None:  # no traverse-time estimate without a position; the next plan retries
            self.counters["plans_before_odometry"] += 1
            return
        self.target = pending
        self.relocation_path = self._relocation_path(pending.array())
        self.fire(Event.FAR_GOAL if self.relocation_path else Event.GOAL)

    def _relocation_path(self, goal: np.ndarray) -> list[tuple[float, float, float]]:
        if not self.config.relocation_enabled or self.robot is None:
            return []
        if np.linalg.norm(goal - self.robot) <= self.config.relocation_distance:
            return []
        return [as_tuple(p) for p in self.graph.relocation_path(self.robot, goal)]

    def _reached_event(self) -> Event:
        if self.state in (State.RELOCATING, State.REVISITING):
            return Event.NODE_REACHED if self.relocation_path else Event.PATH_DONE
        return Event.REACHED

    def fire(self, event: Event) -> None:
        found = transition(self.state, event)
        if found is None:
            self.counters[f"ignored.{self.state}.{event}"] += 1
            return
        next_state, action = found
        getattr(self, f"_{action}")()
        self.state = next_state
        self.out.persist_now = True
        if next_state is State.WAITING:
            self.waiting_since = self.now
            self.offer_next()

    def _send(self, position: tuple[float, float, float], kind: GoalKind, yaw: float | None = None) -> None:
        self.goal_counter += 1
        distance = float(np.linalg.norm(np.asarray(position) - self.robot))
        t_planned = traverse_time(distance, self.config.nominal_speed, self.config.min_traverse_s)
        self.active = ActiveGoal(self.goal_counter, position, kind, self.now, t_planned, yaw=yaw)
        self.out.goals.append(self.active_goal_message())
        if kind != "look":
            self.looks = 0  # a new place: it gets its own look around

    def active_goal_message(self, cancel: bool = False) -> NavGoal:
        goal = self.active
        return NavGoal(
            header=Header(stamp=self.now), goal_id=goal.goal_id, position=Vector3.of(goal.position), kind=goal.kind,
            yaw=goal.yaw, cancel=cancel,
        )

    def _send_goal(self) -> None:
        self.relocation_path = []
        self._send(self.target.position, "explore")

    def _start_relocation(self) -> None:
        self.relocations += 1
        self._send_next_node()

    def _send_next_node(self) -> None:
        self._send(self.relocation_path.pop(0), "relocate")

    def _drop_failed_leg(self) -> None:
        if self.graph.drop_edge(self.robot, self.active.array()):
            self.counters["graph_edges_dropped"] += 1
            self.out.graph_changed = True

    def _abort_relocation(self) -> None:
        self.counters["relocations_aborted"] += 1
        self._drop_failed_leg()
        self._send_goal()

    def _mark_visited(self) -> None:
        self.visited += 1
        self._finish("visited")

    def _mark_failed(self) -> None:
        self.failed += 1
        goal = self.active
        self.out.goals.append(self.active_goal_message(cancel=True))
        if self.config.taboo_enabled:
            cfg = self.config
            t_remaining = goal.remaining_time(self.robot, cfg.nominal_speed)
            duration = taboo_duration(
                goal.t_planned, t_remaining, cfg.taboo_c, cfg.taboo_min_duration_s, cfg.taboo_max_duration_s
            )
            self.taboo.add(self.target.array(), cfg.taboo_volume, self.now, duration)
            self.out.taboo_changed = True
        self._finish("failed")

    def _finish(self, outcome: str) -> None:
        target = self.target
        self.finished.add(target.waypoint_id)
        self.out.events.append(
            WaypointEvent(
                header=Header(stamp=self.now),
                waypoint_id=target.waypoint_id,
                position=Vector3.of(target.position),
                outcome=outcome,
            )
        )
        self.active = self.target = None

    def _declare_complete(self) -> None:
        self.reason = (f"no valid waypoint for {self.config.completion_idle_s:g} s, after looking around from "
                       f"{len(self.looked)} place(s)")

    def progress(self) -> MissionProgress:
        return MissionProgress(
            header=Header(stamp=self.now),
            state=str(self.state),
            complete=self.state is State.COMPLETE,
            reason=self.reason if self.state is State.COMPLETE else "",
            waypoints=sum(t.waypoint_id not in self.finished for t in self.plan),
            taboo_regions=len(self.taboo),
            visited=self.visited,
            failed=self.failed,
            relocations=self.relocations,
            explored_voxels=len(self.explored),
        )
