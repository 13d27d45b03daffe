"""The goal being driven to, the waypoint it serves, and its time budget."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.exploration import GoalKind

Point = tuple[float, float, float]


@dataclass
class Target:
    """A plan waypoint the supervisor committed to (popped from the head of the plan)."""

    waypoint_id: int
    position: Point

    def array(self) -> np.ndarray:
        return np.asarray(self.position)


@dataclass
class ActiveGoal:
    """What the navigation stack was told to reach, and when it has to be there by."""

    goal_id: int
    position: Point
    kind: GoalKind
    sent_at: float
    t_planned: float  # s, estimated traverse time
    path_reported: bool = False  # the estimate came from the nav stack's planned path length
    distance_remaining: float | None = None  # m, last reported by the nav stack
    yaw: float | None = None  # rad, the heading of a "look" goal

    def array(self) -> np.ndarray:
        return np.asarray(self.position)

    def expired(self, now: float, factor: float) -> bool:
        return now - self.sent_at > factor * self.t_planned

    def remaining_time(self, robot: np.ndarray | None, speed: float) -> float:
        """t'_planned: what is left of the estimate, from the nav stack's remaining distance if known."""
        if self.distance_remaining is not None:
            return self.distance_remaining / speed
        if robot is None:
            return self.t_planned
        return float(np.linalg.norm(self.array() - robot)) / speed


def traverse_time(distance: float, speed: float, minimum: float) -> float:
    return max(minimum, distance / speed)


def as_tuple(v: np.ndarray) -> Point:
    return (float(v[0]), float(v[1]), float(v[2]))
