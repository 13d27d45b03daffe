"""The navigation loop (paper Algorithm 2): inputs become events, the policy table picks the action.

Message time only: ``now`` is the latest stamp seen on odometry, navigation status and scans.
Outgoing messages collect in an ``Outbox`` that the node drains after every input.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

import numpy as np

from schemas import Header, NavStatus, Plan, Vector3, WaypointEvent
from schemas.exploration import GoalKind
from services.supervisor.config import SupervisorConfig
from services.supervisor.errors import ClockWentBack, InvalidInput, StaleGoal, StaleStamp, UnknownGoal
from services.supervisor.explored import ExploredRegion
from services.supervisor.goals import ActiveGoal, Point, Target, as_tuple, traverse_time
from services.supervisor.idle import IdleBehaviour
from services.supervisor.mission import MissionState
from services.supervisor.outbox import Outbox
from services.supervisor.policy import Action, Event, State, transition
from services.supervisor.taboo import fitted_half_size, taboo_duration

# Stamps this far behind ``now`` are a new run (a simulator restarted at t = 0) once that many of them
# in a row, none current between them, have gone on that far, each at most the jitter behind the last;
# until then they are dropped, so late or replayed messages cannot end the mission.
CLOCK_RESET_TOLERANCE_S = 5.0
CLOCK_RESET_CONFIRM_MESSAGES, CLOCK_RESET_CONFIRM_S, CLOCK_JITTER_S = 10, 1.0, 0.2


class Supervisor:
    """Turns inputs into events and runs the policy's actions on ``mission``, the whole mutable state."""

    def __init__(
        self, config: SupervisorConfig, counters: Counter | None = None, mission: MissionState | None = None
    ):
        self.config = config
        self.counters = Counter() if counters is None else counters
        self.mission = MissionState.start(config) if mission is None else mission
        self.idle = IdleBehaviour(self.mission, self)
        self.out = Outbox()
        idle = self.idle
        A = Action
        self.actions: dict[Action, Callable[[], None]] = {
            A.SEND_GOAL: self._send_goal, A.START_RELOCATION: self._start_relocation,
            A.SEND_NEXT_NODE: self.send_next_node, A.ABORT_RELOCATION: self._abort_relocation,
            A.MARK_VISITED: self._mark_visited, A.MARK_FAILED: self._mark_failed, A.DROP_TARGET: self._drop_target,
            A.SEND_LOOK: idle.send_look, A.END_LOOK: idle.end_look, A.ABORT_LOOK: idle.abort_look,
            A.START_REVISIT: idle.start_revisit, A.END_REVISIT: idle.end_revisit,
            A.FAIL_REVISIT: idle.fail_revisit, A.ABORT_REVISIT: idle.abort_revisit,
            A.LIFT_TABOO: self._lift_taboo, A.DECLARE_COMPLETE: idle.declare_complete,
        }
        self.last_scan: np.ndarray | None = None  # the newest registered scan's finite points, to fit taboo cubes
        self._behind: tuple[int, float, float] | None = None  # stamps far behind now: how many, first, last

    def reconfigure(self, config: SupervisorConfig) -> None:
        """Thresholds apply from now on; a new voxel size restarts the explored set (announced in full)."""
        m = self.mission
        if config.voxel_size != m.explored.voxel_size:
            m.explored = ExploredRegion(config.voxel_size, config.explored_radius)
            self.out.explored.append(m.explored.full_update(m.now))
        e = m.explored
        e.radius, e.open_radius, e.strip_width = (config.explored_radius, config.explored_open_radius,
                                                  config.explored_strip_width)
        m.graph.node_spacing, m.graph.connect_radius = config.node_spacing, config.connect_radius
        self.config = config
        self.out.persist_now = True

    def take(self) -> Outbox:
        out, self.out = self.out, Outbox()
        return out

    def advance(self, stamp: float) -> None:
        m = self.mission
        if not np.isfinite(stamp):
            raise InvalidInput(f"non-finite stamp {stamp}")
        if stamp >= m.now - CLOCK_RESET_TOLERANCE_S:
            self._behind = None
            m.now = max(m.now, stamp)
            return
        count, first, last = self._behind or (0, stamp, stamp)
        if stamp < last - CLOCK_JITTER_S:  # not a clock going on: count again from here
            count, first, last = 0, stamp, stamp
        count, last = count + 1, max(last, stamp)
        self._behind = (count, first, last)
        what = f"stamp {stamp:.3f} is {m.now - stamp:.1f} s behind the mission clock"
        if count >= CLOCK_RESET_CONFIRM_MESSAGES and last - first >= CLOCK_RESET_CONFIRM_S:
            raise ClockWentBack(f"{what}, and {count} messages in a row have gone on from {first:.3f}")
        raise StaleStamp(what)

    def observe_odom(self, stamp: float, position: np.ndarray, yaw: float | None = None) -> None:
        if not np.all(np.isfinite(position)) or (yaw is not None and not np.isfinite(yaw)):
            raise InvalidInput(f"non-finite robot pose {position}, yaw {yaw}")
        self.advance(stamp)
        m = self.mission
        m.robot = np.asarray(position, dtype=np.float64)
        m.heading = m.heading if yaw is None else float(yaw)
        if m.graph.update(m.robot):
            self.out.graph_changed = self.out.persist_now = True
        self.step()

    def observe_scan(self, stamp: float, points: np.ndarray, sensor: np.ndarray | None) -> None:
        self.advance(stamp)
        m = self.mission
        centre = m.robot if m.robot is not None else sensor
        if centre is None:
            raise InvalidInput("registered scan before any robot position")
        skipped = m.explored.skipped
        points = np.asarray(points)
        self.last_scan = points[np.isfinite(points).all(axis=1)]  # NaN: a return the sensor did not get
        fresh = m.explored.add_scan(points, centre)
        if m.explored.skipped > skipped:
            self.counters["explored_out_of_range"] += m.explored.skipped - skipped
        if len(fresh):
            self.out.explored.append(m.explored.update(fresh, m.now))
        if m.now - m.last_full_explored >= self.config.explored_full_period_s:
            self.out.explored.append(m.explored.full_update(m.now))
            m.last_full_explored = m.now
        self.step()

    def observe_plan(self, plan: Plan) -> None:
        if not (len(plan.ids) == len(plan.points) == len(plan.source_stamps)):
            raise InvalidInput(f"plan lengths differ: {len(plan.ids)} ids, {len(plan.points)} points")
        finite = np.all(np.isfinite(plan.points), axis=1)
        self.counters["plan_points_invalid"] += int((~finite).sum())
        m = self.mission
        m.plan = [Target(int(i), as_tuple(p)) for i, p, ok in zip(plan.ids, plan.points, finite, strict=True) if ok]
        self.counters["plans_empty" if not m.plan else "plans"] += 1
        self.offer_next()

    def observe_revoked(self, ids: list[int]) -> None:
        """Waypoints the validator took back: never offered again; the one driven to is given up."""
        m = self.mission
        m.finished.update(ids)
        if m.target is not None and m.target.waypoint_id in ids:
            self.fire(Event.REVOKED)

    def observe_nav_status(self, status: NavStatus) -> None:
        self.advance(status.stamp)
        m, goal = self.mission, self.mission.active
        if goal is None or status.goal_id != goal.goal_id:
            self.step()  # its stamp still moves the clock
            issued_before = status.goal_id <= m.goal_counter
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
        m = self.mission
        if m.taboo.prune(m.now):
            self.out.taboo_changed = self.out.persist_now = True
        goal = m.active
        if goal is not None:
            near = m.robot is not None and np.linalg.norm(goal.array() - m.robot) < self.config.reach_tolerance
            if near and goal.kind != "look":
                self.fire(self._reached_event())
            elif goal.expired(m.now, self.config.expiry_factor):
                self.fire(Event.EXPIRED)
        if m.state is State.WAITING:
            self.idle.when_idle(m.now - m.waiting_since)

    def offer_next(self) -> None:
        """In a state that takes a new goal, commit to the first pending plan waypoint."""
        m = self.mission
        if m.state not in (State.STARTING, State.WAITING, State.REVISITING, State.COMPLETE):
            return
        pending = m.pending()
        if pending is None:
            return
        if m.robot is None:  # no traverse-time estimate without a position; the next plan retries
            self.counters["plans_before_odometry"] += 1
            return
        m.target = pending
        m.relocation_path = self._relocation_path(pending.array())
        self.fire(Event.FAR_GOAL if m.relocation_path else Event.GOAL)

    def _relocation_path(self, goal: np.ndarray) -> list[Point]:
        robot = self.mission.robot
        if not self.config.relocation_enabled or robot is None:
            return []
        if np.linalg.norm(goal - robot) <= self.config.relocation_distance:
            return []
        return [as_tuple(p) for p in self.mission.graph.relocation_path(robot, goal)]

    def _reached_event(self) -> Event:
        m = self.mission
        if m.state in (State.RELOCATING, State.REVISITING):
            return Event.NODE_REACHED if m.relocation_path else Event.PATH_DONE
        return Event.REACHED

    def fire(self, event: Event) -> None:
        m = self.mission
        found = transition(m.state, event)
        if found is None:
            self.counters[f"ignored.{m.state}.{event}"] += 1
            return
        next_state, action = found
        self.actions[action]()
        m.state = next_state
        self.out.persist_now = True
        if next_state is State.WAITING:
            m.waiting_since = m.now
            self.offer_next()

    def send(self, position: Point, kind: GoalKind, yaw: float | None = None) -> None:
        m = self.mission
        m.goal_counter += 1
        distance = float(np.linalg.norm(np.asarray(position) - m.robot))
        t_planned = traverse_time(distance, self.config.nominal_speed, self.config.min_traverse_s)
        m.active = ActiveGoal(m.goal_counter, position, kind, m.now, t_planned, yaw=yaw)
        self.out.goals.append(m.goal_message())
        if kind != "look":
            m.looks = 0  # a new place: it gets its own look around

    def cancel_active(self) -> None:
        self.out.goals.append(self.mission.goal_message(cancel=True))

    def _send_goal(self) -> None:
        self.mission.relocation_path = []
        self.send(self.mission.target.position, "explore")

    def _start_relocation(self) -> None:
        self.mission.relocations += 1
        self.send_next_node()

    def send_next_node(self) -> None:
        self.send(self.mission.relocation_path.pop(0), "relocate")

    def drop_failed_leg(self) -> None:
        m = self.mission
        if m.graph.drop_edge(m.robot, m.active.array()):
            self.counters["graph_edges_dropped"] += 1
            self.out.graph_changed = True

    def _abort_relocation(self) -> None:
        self.counters["relocations_aborted"] += 1
        self.drop_failed_leg()
        self._send_goal()

    def _mark_visited(self) -> None:
        self.mission.visited += 1
        self._finish("visited")

    def _mark_failed(self) -> None:
        m, cfg = self.mission, self.config
        m.failed += 1
        self.cancel_active()
        if cfg.taboo_enabled:
            t_remaining = m.active.remaining_time(m.robot, cfg.nominal_speed)
            duration = taboo_duration(m.active.t_planned, t_remaining, cfg.taboo_c, cfg.taboo_min_duration_s,
                                      cfg.taboo_max_duration_s)
            target = m.target.array()
            half = fitted_half_size(target, self.last_scan, cfg.taboo_volume ** (1 / 3) / 2, cfg.taboo_min_side / 2)
            m.taboo.add(target, half, m.now, duration)
            self.out.taboo_changed = True
        self._finish("failed")

    def _drop_target(self) -> None:
        m = self.mission
        self.counters["targets_revoked"] += 1
        self.cancel_active()
        m.active = m.target = None
        m.relocation_path = []

    def _lift_taboo(self) -> None:
        m = self.mission
        self.counters["taboo_lifted"] += m.taboo.lift()
        m.looks, m.waiting_since = 0, m.now
        self.out.taboo_changed = self.out.persist_now = True

    def _finish(self, outcome: str) -> None:
        m, target = self.mission, self.mission.target
        m.finished.add(target.waypoint_id)
        self.out.events.append(WaypointEvent(header=Header(stamp=m.now), waypoint_id=target.waypoint_id,
                                             position=Vector3.of(target.position), outcome=outcome))
        m.active = m.target = None
