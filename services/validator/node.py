"""Validator node. Its taboo and explored views and the plan are not persisted: on start it asks the
supervisor for the first two and, with ``recheck_plan``, the planner for the plan; the supervisor
republishes the taboo list on every change and the whole explored set periodically, and the planner
each plan, so a restarted validator converges within one period anyway. The height grid is local and
rebuilt from the next scans.

With ``recheck_plan``, after a scan it checks the plan's waypoints again (once per
``recheck_period_s``): one the scans now place off the ground is published on ``validator/revoked``."""

from __future__ import annotations

from schemas import ExploredUpdate, Odometry, Plan, PointCloud, TabooList, WaypointCandidates
from schemas.keys import CANDIDATES, EXPLORED, ODOM, PLAN, REGISTERED_SCAN, REVOKED, TABOO, WAYPOINTS
from services.validator.config import ValidatorConfig
from services.validator.core import Validator, ValidatorError, empty_batch
from sge.bus import Bus
from sge.node import Node


class ValidatorNode(Node):
    name = "validator"

    def __init__(self, bus: Bus, config: ValidatorConfig):
        super().__init__(bus, config)
        self.core = Validator(config)
        bus.subscribe(ODOM, self.on_odom)
        bus.subscribe(REGISTERED_SCAN, self.on_scan)
        bus.subscribe(TABOO, self.on_taboo)
        bus.subscribe(EXPLORED, self.on_explored)
        bus.subscribe(CANDIDATES, self.on_candidates)
        bus.subscribe(PLAN, self.on_plan)
        if config.request_state_on_start:
            self._request_state()

    def _request_state(self) -> None:
        for msg in self.bus.request(TABOO, timeout=0.5):
            self.on_taboo(msg)
        for msg in self.bus.request(EXPLORED, timeout=0.5):
            self.on_explored(msg)
        if self.config.recheck_plan:  # the planner serves its last plan
            for msg in self.bus.request(PLAN, timeout=0.5):
                self.on_plan(msg)

    def reconfigure(self, config: ValidatorConfig) -> None:
        self.core.reconfigure(config)

    def on_odom(self, msg: Odometry) -> None:
        self.core.set_robot(msg.pose.position.array())

    def on_scan(self, scan: PointCloud) -> None:
        try:
            with self.timings.stage("height_grid"):
                self.core.add_scan(scan)
        except ValidatorError as e:
            self._dropped(e, "scan")
            return
        with self.timings.stage("recheck_plan"):
            revoked = self.core.recheck_plan(scan.stamp)
        if revoked is not None:
            self.counters[f"revoked.{revoked.reason}"] += len(revoked.ids)
            self.log.info("revoked %d planned waypoints (%s): %s", len(revoked.ids), revoked.reason,
                          revoked.ids.tolist())
            self.bus.publish(REVOKED, revoked)

    def on_plan(self, msg: Plan) -> None:
        try:
            self.core.set_plan(msg)
        except ValidatorError as e:
            self._dropped(e, "plan")

    def on_taboo(self, msg: TabooList) -> None:
        try:
            self.core.set_taboo(msg)
        except ValidatorError as e:
            self._dropped(e, "taboo list")

    def on_explored(self, msg: ExploredUpdate) -> None:
        self.core.add_explored(msg)

    def on_candidates(self, msg: WaypointCandidates) -> None:
        try:
            with self.timings.stage("validate"):
                out, _ = self.core.validate(msg)
        except ValidatorError as e:
            self._dropped(e, "candidate batch")
            out = empty_batch(msg, e.reason)
        for reason, count in out.rejected.items():
            self.counters[f"rejected.{reason}"] += count
        self.counters["accepted"] += len(out.points)
        self.bus.publish(WAYPOINTS, out)

    def _dropped(self, error: ValidatorError, what: str) -> None:
        self.count(f"dropped.{error.reason}", "dropped %s: %s", what, error)
