from __future__ import annotations

import logging

import numpy as np

from schemas import Header, MissionProgress, NavGoal, NavStatus, Odometry, PointCloud, Vector3
from schemas.keys import NAV_GOAL, NAV_STATUS, ODOM, PROGRESS, REGISTERED_SCAN
from services.frontier.config import FrontierConfig
from services.frontier.core import nearest_frontier
from services.frontier.grid import Costmap
from sge.bus import Bus
from sge.node import Node


class FrontierNode(Node):
    """Drives the navigation stack to the nearest frontier until none is left."""

    name = "frontier"

    def __init__(self, bus: Bus, config: FrontierConfig):
        super().__init__(bus, config)
        self.costmap: Costmap | None = None
        self.robot: np.ndarray | None = None
        self.now = 0.0
        self.goal: np.ndarray | None = None
        self.goal_id = 0
        self.best_distance = np.inf
        self.last_progress = 0.0
        self.blacklist: list[np.ndarray] = []
        self.no_frontier_since: float | None = None
        self.progress = MissionProgress(state="exploring")
        bus.subscribe(ODOM, self.on_odom)
        bus.subscribe(REGISTERED_SCAN, self.on_scan)
        bus.subscribe(NAV_STATUS, self.on_status)

    def on_odom(self, odom: Odometry) -> None:
        self.robot = odom.pose.position.array()
        self.now = odom.stamp
        if self.goal is None:
            return
        distance = float(np.linalg.norm(self.goal[:2] - self.robot[:2]))
        if distance < self.best_distance - 0.5:
            self.best_distance, self.last_progress = distance, self.now
        elif self.now - self.last_progress > self.config.progress_timeout_s:
            self._give_up("no progress")

    def on_scan(self, scan: PointCloud) -> None:
        if self.robot is None or scan.sensor_pose is None:
            self.count("dropped.no_pose", "dropped scan at %.3f: no robot or sensor pose yet", scan.stamp, level=logging.DEBUG)
            return
        sensor = scan.sensor_pose.position.array()
        if self.costmap is None:
            self.costmap = Costmap(sensor[:2], self.config.extent, self.config.cell_size)
        with self.timings.stage("costmap"):
            self.costmap.update(scan.xyz.astype(np.float64), sensor, self.config)
        if self.goal is None and not self.progress.complete:
            self._next_goal()

    def on_status(self, status: NavStatus) -> None:
        if status.goal_id != self.goal_id or self.goal is None:
            return
        if status.state == "reached":
            self.progress = self.progress.model_copy(update={"visited": self.progress.visited + 1})
            self.goal = None
        elif status.state == "failed":
            self._give_up(status.reason)

    def _give_up(self, reason: str) -> None:
        self.log.info("frontier goal %d failed (%s), blacklisted", self.goal_id, reason)
        self.blacklist.append(self.goal)
        self.progress = self.progress.model_copy(update={"failed": self.progress.failed + 1})
        self.goal = None
        self.bus.publish(NAV_GOAL, NavGoal(header=Header(stamp=self.now), goal_id=self.goal_id,
                                           position=Vector3(), cancel=True))

    def _next_goal(self) -> None:
        with self.timings.stage("frontier_search"):
            target = nearest_frontier(self.costmap, self.robot, self.blacklist, self.config)
        if target is None:
            self.no_frontier_since = self.no_frontier_since if self.no_frontier_since is not None else self.now
            if self.now - self.no_frontier_since >= self.config.completion_idle_s:
                self.progress = self.progress.model_copy(
                    update={"state": "complete", "complete": True, "reason": "no frontier left"})
                self.bus.publish(PROGRESS, self.progress.model_copy(update={"header": Header(stamp=self.now)}))
            return
        self.no_frontier_since = None
        self.goal_id += 1
        self.goal = np.array([target[0], target[1], self.robot[2]])
        self.best_distance, self.last_progress = np.inf, self.now
        self.bus.publish(NAV_GOAL, NavGoal(header=Header(stamp=self.now), goal_id=self.goal_id,
                                           position=Vector3.of(self.goal)))
        self.bus.publish(PROGRESS, self.progress.model_copy(
            update={"header": Header(stamp=self.now), "waypoints": 1, "taboo_regions": len(self.blacklist)}))
