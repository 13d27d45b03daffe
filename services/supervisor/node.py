"""Supervisor node: feeds the core, publishes what it decided, persists the mission state."""

from __future__ import annotations

import logging
from collections.abc import Callable

from schemas import MissionProgress, NavStatus, Odometry, Plan, PointCloud, RevokedWaypoints
from schemas.keys import (
    EXPLORED,
    NAV_GOAL,
    NAV_STATUS,
    ODOM,
    PLAN,
    PROGRESS,
    REGISTERED_SCAN,
    RELOCATION_GRAPH,
    REVOKED,
    TABOO,
    WAYPOINT_EVENTS,
)
from services.supervisor.config import SupervisorConfig
from services.supervisor.core import Supervisor
from services.supervisor.errors import ClockWentBack, StaleGoal, SupervisorError
from services.supervisor.mission import MissionState
from services.supervisor.persistence import ExploredJournal, StateFiles
from services.supervisor.snapshot import from_state, to_state_parts
from sge.bus import Bus
from sge.node import Node


class SupervisorNode(Node):
    name = "supervisor"

    def __init__(self, bus: Bus, config: SupervisorConfig):
        super().__init__(bus, config)
        self.files = None if config.state_dir is None else StateFiles(config.state_dir)
        self.journal = None if config.state_dir is None else ExploredJournal(config.state_dir)
        self.core = self._load()
        self.resumed = self.mission.goal_counter > 0
        self._last_progress: MissionProgress | None = None
        self._last_progress_at = float("-inf")
        self._last_save_at = float("-inf")
        bus.subscribe(ODOM, lambda m: self._handle("odom", self._on_odom, m))
        bus.subscribe(REGISTERED_SCAN, lambda m: self._handle("scan", self._on_scan, m))
        bus.subscribe(PLAN, lambda m: self._handle("plan", self._on_plan, m))
        bus.subscribe(NAV_STATUS, lambda m: self._handle("nav_status", self._on_nav_status, m))
        bus.subscribe(REVOKED, lambda m: self._handle("revoked", self._on_revoked, m))
        bus.serve(TABOO, lambda: self.mission.taboo.message(self.mission.now))
        bus.serve(EXPLORED, lambda: self.mission.explored.full_update(self.mission.now))
        bus.serve(RELOCATION_GRAPH, lambda: self.mission.graph.message(self.mission.now))
        bus.serve(PROGRESS, lambda: self.mission.progress())
        self._announce()
        if self.resumed:  # the saved plan is up to persist_period_s old: take the planner's
            for plan in bus.request(PLAN, timeout=self.config.plan_request_timeout_s):
                self._handle("plan", self._on_plan, plan)

    @property
    def mission(self) -> MissionState:
        return self.core.mission

    def _load(self) -> Supervisor:
        """The newest saved mission that restores whole; files that do not are moved aside, never fatal."""
        if self.files is None:
            return Supervisor(self.config, self.counters)
        mission = self.files.load(from_state)
        for bad in self.files.rejected:
            self.counters[f"state_rejected.{bad.error.reason}"] += 1
            aside = f"moved to {bad.moved_to.name}" if bad.moved_to else "could not be moved aside"
            self.log.warning("rejected state file %s (%s, %s): %s", bad.path, bad.error.reason, aside, bad.error)
        if mission is None:
            self.journal.clear()  # a new mission
            return Supervisor(self.config, self.counters)
        self.counters["state_restored"] += 1
        try:
            caught_up = len(mission.explored.add_voxels(self.journal.read()))  # explored after the file was written
        except OSError as e:
            caught_up = 0
            self.log.warning("explored journal %s unreadable, the state file's explored set stands: %s",
                             self.journal.path, e)
        self.log.info("resumed mission: state %s, goal %d, %d taboo regions, %d explored voxels (%d from the journal)",
                      mission.state, mission.goal_counter, len(mission.taboo), len(mission.explored), caught_up)
        return Supervisor(self.config, self.counters, mission)

    def _on_clock(self, msg) -> None:
        first = self._clock < 0
        super()._on_clock(msg)
        if first:  # lock-stepped, the clock starts once every observer is alive: a live view gets the sets too
            self._announce()

    def _announce(self) -> None:
        """Late joiners and a resumed mission: the current taboo list, graph, explored set and goal."""
        m = self.mission
        self.bus.publish(TABOO, m.taboo.message(m.now))
        self.bus.publish(RELOCATION_GRAPH, m.graph.message(m.now))
        self.bus.publish(EXPLORED, m.explored.full_update(m.now))
        if self.resumed and m.active is not None:
            self.bus.publish(NAV_GOAL, m.goal_message())
        self._publish_progress(force=True)

    def close(self) -> None:
        self._persist(now=True)
        if self.journal is not None:
            self.journal.close()

    def reconfigure(self, config: SupervisorConfig) -> None:
        if config.state_dir != (None if self.files is None else self.files.dir):
            self.files = None if config.state_dir is None else StateFiles(config.state_dir)
            if self.journal is not None:
                self.journal.close()
            self.journal = None if config.state_dir is None else ExploredJournal(config.state_dir)
        self.core.reconfigure(config)
        self._flush()

    def _on_odom(self, msg: Odometry) -> None:
        self.core.observe_odom(msg.stamp, msg.pose.position.array(), msg.pose.yaw)

    def _on_scan(self, msg: PointCloud) -> None:
        sensor = None if msg.sensor_pose is None else msg.sensor_pose.position.array()
        self.core.observe_scan(msg.stamp, msg.xyz, sensor)

    def _on_plan(self, msg: Plan) -> None:
        self.core.observe_plan(msg)

    def _on_revoked(self, msg: RevokedWaypoints) -> None:
        self.core.observe_revoked(msg.ids.tolist())

    def _on_nav_status(self, msg: NavStatus) -> None:
        if msg.goal_id < 0:
            self.counters["nav_status_without_goal"] += 1
            return
        self.core.observe_nav_status(msg)

    def _handle(self, stage: str, handler: Callable, msg) -> None:
        try:
            with self.timings.stage(stage):
                self._run(handler, msg)
        except SupervisorError as e:
            self._failed(stage, e)
        self._flush()

    def _run(self, handler: Callable, msg) -> None:
        try:
            handler(msg)
        except ClockWentBack as e:
            self.log.warning("the clock went back (%s): starting a new mission", e)
            self.counters["missions_reset"] += 1
            self.core = Supervisor(self.config, self.counters)
            handler(msg)

    def _failed(self, stage: str, error: SupervisorError) -> None:
        level = logging.DEBUG if isinstance(error, StaleGoal) else logging.WARNING  # stale statuses are normal
        self.count(f"dropped.{stage}.{error.reason}", "dropped %s: %s", stage, error, level=level)

    def _flush(self) -> None:
        out, m = self.core.take(), self.mission
        for goal in out.goals:
            self.bus.publish(NAV_GOAL, goal)
        for event in out.events:
            self.bus.publish(WAYPOINT_EVENTS, event)
        if out.taboo_changed:
            self.bus.publish(TABOO, m.taboo.message(m.now))
        for update in out.explored:
            if self.journal is not None and not update.full:
                try:
                    self.journal.append(update.voxels)
                except OSError as e:
                    self.count("state_save_failed", "could not append to the explored journal: %s", e, level=logging.ERROR)
            self.bus.publish(EXPLORED, update)
        if out.graph_changed:
            self.bus.publish(RELOCATION_GRAPH, m.graph.message(m.now))
        self._publish_progress()
        self._persist(out.persist_now)

    def _publish_progress(self, force: bool = False) -> None:
        m = self.mission
        progress = m.progress()
        changed = self._last_progress is None or progress.model_copy(update={"header": self._last_progress.header}) != self._last_progress
        if force or changed or m.now - self._last_progress_at >= self.config.progress_period_s:
            self.bus.publish(PROGRESS, progress)
            self._last_progress, self._last_progress_at = progress, m.now

    def _persist(self, now: bool) -> None:
        """``now``: a decision changed, write it durably at once; else at most every persist_period_s."""
        if self.files is None:
            return
        m = self.mission
        if not now and m.now - self._last_save_at < self.config.persist_period_s:
            return
        try:
            self.files.save(*to_state_parts(m), durable=now)
        except OSError as e:
            self.counters["state_save_failed"] += 1
            self.log.error("could not save the mission state: %s", e)
            return
        self._last_save_at = m.now
