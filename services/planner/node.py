"""The planner on the bus: waypoints, revocations, odometry, explored region, taboo list and waypoint events
in; plans out.

Two plans per new batch: when a batch of validated waypoints changes the goal list, the planner
publishes at once the warm start (the previous order with the new waypoints put in by cheapest
insertion: no search), then runs the time-limited search from it and publishes the improved plan
when it differs and is not more costly. Both are valid receding-horizon plans (every goal, from the
robot's position), so a new waypoint reaches navigation without waiting for the search. Other
triggers publish the searched plan only.

When it re-solves: on every batch that changed the goal list, on every removal (explored, taboo,
visited, failed, revoked by the validator, bound lowered), and on odometry only once the robot has moved
``resolve_distance`` since the last solve (never on every odometry message). Every change is
written to the state file before the plan goes out, so a restarted planner continues the mission.

Counters are ``<what>.<reason>``: ``rejected.*`` new waypoints refused, ``removed.*`` goals taken off
the list, ``dropped.*`` messages refused whole, ``state_rejected.*`` a state file moved aside at start.
"""

from __future__ import annotations

import numpy as np

from schemas import (
    ExploredUpdate,
    Header,
    Odometry,
    Plan,
    RevokedWaypoints,
    TabooList,
    ValidatedWaypoints,
    WaypointEvent,
)
from schemas.keys import EXPLORED, ODOM, PLAN, REVOKED, TABOO, WAYPOINT_EVENTS, WAYPOINTS
from schemas.regions import TabooRegions
from services.planner import polish
from services.planner.config import PlannerConfig
from services.planner.core import GoalRoute, Planner
from services.planner.state import load_state, save_state
from sge.bus import Bus
from sge.node import Node
from sge.state_files import CorruptState, move_aside


class PlannerNode(Node):
    name = "planner"

    def __init__(self, bus: Bus, config: PlannerConfig):
        super().__init__(bus, config)
        self.planner = Planner(config)
        if config.polish_share > 0:
            polish.warm_up()  # compile or load the polish now, not inside the first solve's time limit
        self.solved_at: np.ndarray | None = None  # robot position at the last solve
        self.seq = 0
        self.last_plan: Plan | None = None
        self._restore()
        bus.subscribe(WAYPOINTS, self.on_waypoints)
        bus.subscribe(ODOM, self.on_odom)
        bus.subscribe(EXPLORED, self.on_explored)
        bus.subscribe(TABOO, self.on_taboo)
        bus.subscribe(WAYPOINT_EVENTS, self.on_event)
        bus.subscribe(REVOKED, self.on_revoked)
        bus.serve(PLAN, lambda: self.last_plan)  # a restarted supervisor's plan: this one, not its saved one
        # What changed while it was down, or since its file was written: the supervisor's whole sets.
        for msg in bus.request(TABOO, timeout=0.5):
            self.on_taboo(msg)
        for msg in bus.request(EXPLORED, timeout=0.5):
            self.on_explored(msg)

    def on_waypoints(self, msg: ValidatedWaypoints) -> None:
        if len(msg.points) != len(msg.utility):
            self.count("dropped.malformed_batch", "dropped batch at %.3f: %d points, %d utilities",
                       msg.stamp, len(msg.points), len(msg.utility))
            return
        self.planner.tick(msg.stamp)
        with self.timings.stage("add"):
            result, rejected = self.planner.add_waypoints(msg.points, msg.utility, msg.stamp)
        self.counters["added"] += len(result.added)
        self.counters["merged"] += result.merged
        self.counters["removed.merged_full"] += len(result.merged_full)
        self.counters["removed.full"] += len(result.dropped)
        for reason, count in rejected.items():
            self.counters[f"rejected.{reason}"] += count
        if result.added or result.merged_full or result.dropped:
            self._changed_by_batch()

    def on_odom(self, msg: Odometry) -> None:
        self.planner.tick(msg.stamp)
        self.planner.set_robot(msg.pose.position.array(), msg.pose.yaw)
        if not len(self.planner.goals):
            return
        if self.solved_at is None or np.linalg.norm(self.planner.robot - self.solved_at) >= self.config.resolve_distance:
            self._changed()

    def on_explored(self, msg: ExploredUpdate) -> None:
        self.planner.tick(msg.stamp)
        removed = self.planner.update_explored(msg.voxel_size, msg.voxels, msg.full)
        self.counters["removed.explored"] += len(removed)
        self._changed(replan=bool(removed))

    def on_taboo(self, msg: TabooList) -> None:
        try:
            taboo = TabooRegions(msg.centres, msg.half_sizes, msg.expires)
        except ValueError as e:
            self.count("dropped.malformed_taboo", "dropped taboo list at %.3f: %s", msg.stamp, e)
            return
        self.planner.tick(msg.stamp)
        removed = self.planner.update_taboo(taboo)
        self.counters["removed.taboo"] += len(removed)
        self._changed(replan=bool(removed))

    def on_event(self, msg: WaypointEvent) -> None:
        self.planner.tick(msg.stamp)
        removed = self.planner.remove([msg.waypoint_id])
        if not removed:
            self.counters["dropped.unknown_waypoint"] += 1
            return
        self.counters[f"removed.{msg.outcome}"] += 1
        self._changed()

    def on_revoked(self, msg: RevokedWaypoints) -> None:
        self.planner.tick(msg.stamp)
        removed = self.planner.remove(msg.ids.tolist())
        self.counters["removed.revoked"] += len(removed)
        self._changed(replan=bool(removed))

    def reconfigure(self, config: PlannerConfig) -> None:
        merged, dropped = self.planner.set_params(config)
        self.counters["removed.merged_full"] += len(merged)
        self.counters["removed.full"] += len(dropped)
        if merged or dropped:
            self._changed()

    def _changed(self, replan: bool = True) -> None:
        """Re-solve (when asked and possible), persist, then publish."""
        plan = self._solve() if replan else None
        self._save()
        if plan is not None:
            self._publish(plan)

    def _changed_by_batch(self) -> None:
        """Insertion plan out first, then the searched plan if it is different and no worse."""
        if self.planner.robot is None:
            self._changed()
            return
        first_solve = not self.planner.order
        with self.timings.stage("insert"):
            quick = self.planner.insertion_route()
        first = self._message(quick)
        self._save()
        self._publish(first)
        self.counters["insertion_plans"] += 1
        if first_solve:
            self.planner.order = []  # nothing to warm-start from: let the search start cold
        plan = self._solve()
        if plan is None:
            self.planner.order = quick.ids
            return
        if plan.cost > first.cost or plan.ids.tolist() == quick.ids:
            self.planner.order = quick.ids  # keep what went out
            self.seq -= 1
            self.counters["search_not_better"] += 1
            return
        self._save()
        self._publish(plan)
        self.counters["improved_plans"] += 1

    def _solve(self) -> Plan | None:
        if self.planner.robot is None:
            self.counters["solve_deferred_no_pose"] += 1
            return None
        try:
            with self.timings.stage("solve"):
                result = self.planner.solve()
        except RuntimeError as e:
            self.count("solve_failed", "no plan: %s", e)
            return None
        self.solved_at = self.planner.robot.copy()
        self.counters["warm_starts" if result.warm else "cold_starts"] += 1
        self.counters["solve_fallback"] += int(result.fallback)
        return self._message(result)

    def _message(self, result: GoalRoute) -> Plan:
        self.seq += 1
        return Plan(
            header=Header(stamp=self.planner.now, frame_id="world", seq=self.seq),
            ids=np.array(result.ids, dtype=np.int64),
            points=result.points,
            source_stamps=result.stamps,
            cost=result.cost,
            solve_ms=result.solve_ms,
        )

    def _publish(self, plan: Plan) -> None:
        self.last_plan = plan
        self.bus.publish(PLAN, plan)

    def _save(self) -> None:
        path = self.config.state_path()
        if path is None:
            return
        extra = {"seq": self.seq, "solved_at": None if self.solved_at is None else self.solved_at.tolist()}
        if self.last_plan is not None:
            extra["plan_cost"], extra["plan_solve_ms"] = self.last_plan.cost, self.last_plan.solve_ms
        try:
            with self.timings.stage("save"):
                save_state(self.planner, path, extra)
        except OSError as e:
            self.count("state_save_failed", "could not save state to %s: %s", path, e)

    def _restore(self) -> None:
        """Continue the saved mission: same goal list, ids, regions and order; republish the last plan.
        A file that does not restore whole is moved aside and the planner starts empty: never fatal."""
        path = self.config.state_path()
        if path is None or not path.exists():
            return
        try:
            extra = load_state(self.planner, path)
            plan = self._saved_plan(extra) if self.planner.order else None
        except CorruptState as e:
            self.planner = Planner(self.config)  # the saved plan may fail after the planner took the state
            self.counters[f"state_rejected.{e.reason}"] += 1
            aside = move_aside(path)
            where = f"moved to {aside.name}" if aside else "could not be moved aside"
            self.log.warning("starting empty: rejected state file %s (%s, %s): %s", path, e.reason, where, e)
            return
        self.counters["state_restored"] += 1
        self.seq = int(extra.get("seq", 0))
        self.solved_at = None if extra.get("solved_at") is None else np.array(extra["solved_at"])
        self.log.info("restored %d waypoints from %s", len(self.planner.goals), path)
        if plan is not None:
            self._publish(plan)

    def _saved_plan(self, extra: dict) -> Plan:
        waypoints = [self.planner.goals.get(i) for i in self.planner.order]
        try:
            return Plan(
                header=Header(stamp=self.planner.now, frame_id="world", seq=int(extra.get("seq", 0))),
                ids=np.array(self.planner.order, dtype=np.int64),
                points=np.array([w.point for w in waypoints]).reshape(-1, 3),
                source_stamps=np.array([w.stamp for w in waypoints], dtype=float),
                cost=float(extra.get("plan_cost", 0.0)),
                solve_ms=float(extra.get("plan_solve_ms", 0.0)),
            )
        except ValueError as e:  # pydantic's validation errors among them
            raise CorruptState(f"the saved plan is an invalid message: {e}") from e
