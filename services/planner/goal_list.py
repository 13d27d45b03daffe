"""The bounded goal list: validated waypoints with stable ids, their source stamps and utilities.

Bound and drop policy: at most ``max_nodes`` waypoints (the paper's real-time limit for the TSP).
A new waypoint within the merge radius of a kept one (or of an earlier one of its batch) is merged
away; past half full that radius grows with the fill (``merge_growth``), so a filling list takes in
waypoints farther apart. When a batch would still overflow the list, the list merges its closest
pair, as often as it must (``merge_when_full``): the newer of the two goes, the older keeps its id and
place. A full list so gives up density rather than whole regions: its goals stay spread over what it took in.

With ``merge_when_full`` off, the surplus is dropped from the existing waypoints and the new batch
together, by ``drop_policy``:

- ``oldest`` (default): the lowest ids go first. New waypoints carry what the robot sees now; the
  oldest were seen longest ago and have had the most chances to be visited or explored.
- ``lowest_utility``: the lowest utility goes first (ties: the oldest).
- ``farthest``: the farthest from the robot goes first (ties: the oldest).

The head of the current plan (the goal the robot is driving to) is never merged away or dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from services.planner.distance import DistanceMatrix

DropPolicy = Literal["oldest", "lowest_utility", "farthest"]


@dataclass
class Waypoint:
    id: int
    point: np.ndarray
    stamp: float  # the source frame's stamp (ValidatedWaypoints header)
    utility: float
    slot: int = 0  # row/column in the distance matrix


@dataclass
class AddResult:
    added: list[int] = field(default_factory=list)
    merged: int = 0  # within merge_radius of an existing (or earlier) waypoint
    merged_full: list[int] = field(default_factory=list)  # ids removed as the newer of the closest pair (old or new)
    dropped: list[int] = field(default_factory=list)  # ids removed by drop_policy (old or new)


class GoalList:
    def __init__(self, max_nodes: int, merge_radius: float = 0.0, drop_policy: DropPolicy = "oldest",
                 merge_growth: float = 1.0, merge_when_full: bool = False):
        self.max_nodes = max_nodes
        self.merge_radius = merge_radius
        self.merge_growth = merge_growth
        self.merge_when_full = merge_when_full
        self.drop_policy: DropPolicy = drop_policy
        self.matrix = DistanceMatrix(max_nodes)
        self._goals: dict[int, Waypoint] = {}
        self.next_id = 0

    def __len__(self) -> int:
        return len(self._goals)

    def __contains__(self, waypoint_id: int) -> bool:
        return waypoint_id in self._goals

    def waypoints(self) -> list[Waypoint]:
        """In id order (the order the solver numbers its nodes)."""
        return [self._goals[i] for i in sorted(self._goals)]

    def get(self, waypoint_id: int) -> Waypoint:
        return self._goals[waypoint_id]

    def points(self) -> np.ndarray:
        return np.array([w.point for w in self.waypoints()]).reshape(-1, 3)

    def add(self, points: np.ndarray, utility: np.ndarray, stamp: float, protect: int | None = None) -> AddResult:
        result = AddResult()
        for point, u in zip(np.asarray(points, dtype=float), np.asarray(utility, dtype=float), strict=True):
            if self._near_existing(point):
                result.merged += 1
                continue
            result.added.append(self._insert(Waypoint(self.next_id, point.copy(), float(stamp), float(u))))
            self.next_id += 1
        result.merged_full, result.dropped = self.enforce_bound(protect)
        result.added = [i for i in result.added if i in self._goals]
        return result

    def restore(self, waypoint: Waypoint) -> None:
        """Put back a waypoint from saved state, keeping its id."""
        self._insert(waypoint)
        self.next_id = max(self.next_id, waypoint.id + 1)

    def remove(self, ids) -> list[int]:
        removed = []
        for waypoint_id in ids:
            waypoint = self._goals.pop(int(waypoint_id), None)
            if waypoint is not None:
                self.matrix.remove(waypoint.slot)
                removed.append(waypoint.id)
        return removed

    def enforce_bound(self, protect: int | None = None) -> tuple[list[int], list[int]]:
        """Back within the bound: the ids merged away (``merge_when_full``), then those dropped."""
        merged = []
        while self.merge_when_full and len(self._goals) > self.max_nodes:
            merged += self.remove([self._newer_of_closest_pair(protect).id])
        surplus = len(self._goals) - self.max_nodes
        if surplus <= 0:
            return merged, []
        candidates = [w for w in self._goals.values() if w.id != protect]
        candidates.sort(key=self._drop_key)
        return merged, self.remove([w.id for w in candidates[:surplus]])

    def _newer_of_closest_pair(self, protect: int | None) -> Waypoint:
        goals = list(self._goals.values())
        gaps = self.matrix.sub([w.slot for w in goals])[1:, 1:]
        np.fill_diagonal(gaps, np.inf)
        a, b = sorted(np.unravel_index(np.argmin(gaps), gaps.shape), key=lambda k: goals[k].id)
        return goals[a] if goals[b].id == protect else goals[b]

    def _drop_key(self, w: Waypoint) -> tuple:
        if self.drop_policy == "lowest_utility":
            return (w.utility, w.id)
        if self.drop_policy == "farthest":
            return (-float(np.linalg.norm(w.point - self.matrix.robot())), w.id)
        return (w.id,)

    def _insert(self, waypoint: Waypoint) -> int:
        waypoint.slot = self.matrix.add(waypoint.point)
        self._goals[waypoint.id] = waypoint
        return waypoint.id

    def current_merge_radius(self) -> float:
        """``merge_radius`` up to half full, then growing linearly to ``merge_growth`` times that at the bound."""
        over_half = min(1.0, max(0.0, 2 * len(self._goals) / self.max_nodes - 1))
        return self.merge_radius * (1 + (self.merge_growth - 1) * over_half)

    def _near_existing(self, point: np.ndarray) -> bool:
        radius = self.current_merge_radius()
        if radius <= 0 or not self._goals:
            return False
        gaps = np.linalg.norm(self.points() - point, axis=1)
        return bool(gaps.min() < radius)
