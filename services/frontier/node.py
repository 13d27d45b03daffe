from __future__ import annotations

import logging

import numpy as np

from schemas import Header, MissionProgress, NavGoal, NavStatus, Odometry, PointCloud, Vector3
from schemas.keys import NAV_GOAL, NAV_STATUS, ODOM, PROGRESS, REGISTERED_SCAN
from services.frontier.config import FrontierConfig
from services.frontier.core import nearest_frontier
from services.frontier.grid import Costmap
from services.frontier.nbv import next_best_view, view_sensors
from services.frontier.voxels import VoxelMap
from sge.bus import Bus
from sge.node import Node


class FrontierNode(Node):
    """Drives the navigation stack to the nearest frontier (or the next best view) until none is left."""

    name = "frontier"

    def __init__(self, bus: Bus, config: FrontierConfig):
        super().__init__(bus, config)
        self.costmap: Costmap | None = None
        self.voxels: VoxelMap | None = None  # next_best_view: what the LiDAR has seen, in 3-D
        self.robot: np.ndarray | None = None
        self.now = 0.0
        self.goal: np.ndarray | None = None  # what the navigation stack drives to
        self.view: np.ndarray | None = None  # and where it leads: the frontier, or the view on whose route it lies
        self.goal_id = 0
        self.best_distance = np.inf
        self.last_progress = 0.0
        self.blacklist: list[np.ndarray] = []
        self.no_frontier_since: float | None = None
        self.progress = MissionProgress(state="exploring")
        self.views_taken: list[np.ndarray] = []  # next_best_view: the viewpoints reached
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
            if self.config.strategy == "next_best_view":
                self.voxels = VoxelMap(sensor, self.config)
        with self.timings.stage("costmap"):
            self.costmap.update(scan.xyz.astype(np.float64), sensor, self.config)
        if self.voxels is not None:
            with self.timings.stage("voxels"):
                self.voxels.update(scan.xyz.astype(np.float64), sensor)
                self.voxels.mark_unseeable(sensor)
        if self.goal is not None and self.voxels is not None and self._seen(self.view):
            self.count("goals.seen_on_the_way", "goal %d: its view was seen on the way, the next one", self.goal_id,
                       level=logging.DEBUG)
            self.goal = None
        if self.goal is None and not self.progress.complete:
            self._next_goal()

    def on_status(self, status: NavStatus) -> None:
        if status.goal_id != self.goal_id or self.goal is None:
            return
        if status.state == "reached":
            self.progress = self.progress.model_copy(update={"visited": self.progress.visited + 1})
            if np.array_equal(self.goal[:2], self.view):
                self.views_taken.append(self.view)
            self.goal = None
        elif status.state == "failed":
            self._give_up(status.reason)

    def _seen(self, view: np.ndarray) -> bool:
        """A viewpoint whose unseen volume was mapped from elsewhere is no longer worth driving to."""
        with self.timings.stage("goal_gain"):
            sensor = view_sensors(self.costmap, self.costmap.index(view)[None], self.robot[2], self.config)
            return float(self.voxels.gain(sensor)[0]) < self.config.min_gain

    def _give_up(self, reason: str) -> None:
        self.log.info("frontier goal %d failed (%s), blacklisted", self.goal_id, reason)
        self.blacklist.append(self.goal)
        if not np.array_equal(self.goal[:2], self.view):  # a point on the way to a view: the view too
            self.blacklist.append(np.array([*self.view, self.goal[2]]))
        self.progress = self.progress.model_copy(update={"failed": self.progress.failed + 1})
        self.goal = None
        self.bus.publish(NAV_GOAL, NavGoal(header=Header(stamp=self.now), goal_id=self.goal_id,
                                           position=Vector3(), cancel=True))

    @property
    def _none_left(self) -> str:
        return "no frontier left" if self.config.strategy == "nearest" else "no view left worth driving to"

    def _next_goal(self) -> None:
        with self.timings.stage("frontier_search"):
            if self.config.strategy == "nearest":
                frontier = nearest_frontier(self.costmap, self.robot, self.blacklist, self.config)
                found = None if frontier is None else (frontier, frontier)
            else:
                found = next_best_view(self.costmap, self.voxels, self.robot, self.blacklist, self.config,
                                       self.views_taken)
        if found is None:
            self.no_frontier_since = self.no_frontier_since if self.no_frontier_since is not None else self.now
            if self.now - self.no_frontier_since >= self.config.completion_idle_s:
                self.progress = self.progress.model_copy(
                    update={"state": "complete", "complete": True, "reason": self._none_left})
                self.bus.publish(PROGRESS, self.progress.model_copy(update={"header": Header(stamp=self.now)}))
            return
        self.no_frontier_since = None
        self.view, target = found
        self.goal_id += 1
        self.goal = np.array([target[0], target[1], self.robot[2]])
        self.best_distance, self.last_progress = np.inf, self.now
        self.bus.publish(NAV_GOAL, NavGoal(header=Header(stamp=self.now), goal_id=self.goal_id,
                                           position=Vector3.of(self.goal)))
        self.bus.publish(PROGRESS, self.progress.model_copy(
            update={"header": Header(stamp=self.now), "waypoints": 1, "taboo_regions": len(self.blacklist)}))
