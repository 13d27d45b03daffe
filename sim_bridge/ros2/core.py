"""The bridge's logic beyond conversion: which SGE topic a ROS message becomes (and what it borrows
from the odometry), and the navigation result back to the supervisor. Pure: no transport."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from schemas import Header, Message, NavGoal, NavStatus, Odometry, PointCloud
from schemas.keys import CAMERA_INFO, DEPTH, LIDAR, ODOM, REGISTERED_SCAN, RGB, WHEEL_ODOM, Topic
from sim_bridge.ros2.config import GoalSettings, InputSettings, TopicMap
from sim_bridge.ros2.convert import to_sge

SGE_TOPICS: dict[str, Topic] = {"rgb": RGB, "depth": DEPTH, "camera_info": CAMERA_INFO, "lidar": LIDAR,
                                "registered_scan": REGISTERED_SCAN, "odometry": ODOM, "wheel_odometry": WHEEL_ODOM}


class Inputs:
    """ROS messages of the topic table -> (SGE topic, message). A registered scan carries the latest
    odometry pose as its sensor origin (what the explored-volume check ray-casts from)."""

    def __init__(self, settings: InputSettings):
        self.settings = settings
        self.by_topic: dict[str, TopicMap] = {t.ros: t for t in settings.enabled()}
        self.odometry: Odometry | None = None

    def convert(self, topic: TopicMap, msg, seq: int = 0) -> tuple[Topic, Message]:
        out = to_sge(topic, msg, self.settings, seq)
        if topic.sge == "odometry":
            self.odometry = out
        elif topic.sge == "registered_scan":
            out = self._with_sensor_pose(out)
        return SGE_TOPICS[topic.sge], out

    def _with_sensor_pose(self, scan: PointCloud) -> PointCloud:
        odom = self.odometry
        if odom is None or abs(scan.stamp - odom.stamp) > self.settings.sensor_pose_max_age_s:
            return scan
        return scan.model_copy(update={"sensor_pose": odom.pose})


@dataclass(frozen=True)
class Command:
    """What the navigation stack is told: a point (/way_point) and a pose's heading (Nav2)."""

    goal: NavGoal
    point: np.ndarray
    yaw: float


class GoalMonitor:
    """The active goal against the robot's odometry: reached within the tolerance, preempted by a new
    goal, cancelled. Timeouts stay the supervisor's (it expires a goal at 150 % of its time)."""

    def __init__(self, settings: GoalSettings):
        self.settings = settings
        self.active: NavGoal | None = None
        self.robot: Odometry | None = None

    def _status(self, goal: NavGoal, state: str, reason: str = "", remaining: float = 0.0) -> NavStatus:
        stamp = max(goal.stamp, self.robot.stamp if self.robot else goal.stamp)
        return NavStatus(header=Header(stamp=stamp, frame_id=self.settings.frame_id), goal_id=goal.goal_id,
                         state=state, reason=reason, distance_remaining=remaining)

    def _distance(self, goal: NavGoal) -> float:
        if self.robot is None:
            return 0.0
        return float(np.hypot(*(goal.position.array()[:2] - self.robot.pose.position.array()[:2])))

    def on_goal(self, goal: NavGoal) -> tuple[Command | None, list[NavStatus]]:
        if goal.cancel:
            if self.active is None or self.active.goal_id != goal.goal_id:
                return None, []
            self.active = None
            return self._stop(goal), [self._status(goal, "failed", "cancelled")]
        statuses = [] if self.active is None else [self._status(self.active, "failed", "preempted")]
        self.active = None
        if goal.kind == "look" and goal.yaw is None:
            return None, statuses + [self._status(goal, "failed", "look goal without yaw")]
        self.active = goal
        return self._command(goal), statuses + [self._status(goal, "active", remaining=self._distance(goal))]

    def _command(self, goal: NavGoal) -> Command:
        here = goal.position.array()
        if goal.kind == "look":  # no heading on /way_point: a point a little way along it
            ahead = self.settings.look_ahead_m * np.array([math.cos(goal.yaw), math.sin(goal.yaw), 0.0])
            return Command(goal, here + ahead, goal.yaw)
        yaw = self.robot.pose.yaw if self.robot else 0.0
        if self._distance(goal) > 1e-3:  # arrive facing the way it came
            start = self.robot.pose.position.array()
            yaw = math.atan2(here[1] - start[1], here[0] - start[0])
        return Command(goal, here, yaw)

    def _stop(self, goal: NavGoal) -> Command | None:
        """Cancelled: the goal becomes where the robot is."""
        if self.robot is None:
            return None
        return Command(goal, self.robot.pose.position.array(), self.robot.pose.yaw)

    def on_odometry(self, odom: Odometry) -> list[NavStatus]:
        self.robot = odom
        goal = self.active
        outcome = None if goal is None else self._outcome(goal, odom)
        if outcome is None:
            return []
        self.active = None
        return [self._status(goal, *outcome)]

    def _outcome(self, goal: NavGoal, odom: Odometry) -> tuple[str, str] | None:
        """(state, reason) once the goal is over, None while it is not."""
        s = self.settings
        if goal.kind == "look":
            error = math.remainder(goal.yaw - odom.pose.yaw, 2 * math.pi)
            return ("reached", "") if abs(error) <= math.radians(s.look_tolerance_deg) else None
        if self._distance(goal) > s.reach_tolerance_m:
            return None
        if abs(goal.position.z - odom.pose.position.z) > s.level_tolerance_m:
            return "failed", "goal on another level"
        return "reached", ""
