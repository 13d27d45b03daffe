"""Algorithm 1's optimisation loop without a bus: goal list, incremental matrix, receding-horizon TSP.

Each update returns what changed; the node decides when to re-solve and publishes the plan.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from pydantic import Field

from schemas.exploration import MAX_WAYPOINTS
from schemas.geometry import wrap_angle
from schemas.regions import ExploredVoxels, TabooRegions
from services.planner.goal_list import AddResult, DropPolicy, GoalList, Waypoint
from services.planner.tsp import SolverSettings, cheapest_insertion, solve_receding

ReturnTo = Literal["none", "origin", "mission_start"]


class PlannerParams(SolverSettings):
    """The algorithm's parameters (the service config adds transport and state settings)."""

    max_nodes: int = Field(100, ge=1, le=MAX_WAYPOINTS)  # the paper's real-time bound on the goal list; a Plan holds it
    drop_policy: DropPolicy = "oldest"  # what goes when the list is full (see goal_list.py)
    merge_radius: float = Field(1.0, ge=0)  # m; a new waypoint this close to a kept one is not added
    # Past half full the merge radius grows linearly to this many times merge_radius at the bound: a
    # filling list takes in waypoints farther apart, rather than dropping old ones when full (1: fixed)
    merge_growth: float = Field(3.0, ge=1)
    # A full list merges its closest pair rather than dropping by drop_policy (see goal_list.py)
    merge_when_full: bool = True
    # The cost of ending the route: "none" = zero (paper default, open path), else the distance
    # back to (0, 0, 0) or to the first robot position seen, times return_weight.
    return_to: ReturnTo = "none"
    return_weight: float = Field(1.0, ge=0)
    # m per rad: the first leg costs this much more per radian it turns away from the robot's heading,
    # so that a goal behind the robot is taken only when it saves that much distance (0: the paper's
    # Euclidean cost).
    heading_weight: float = Field(0.0, ge=0)
    cost_scale: float = Field(1000.0, gt=0)  # metres -> integer solver cost (1000: millimetres)


@dataclass
class GoalRoute:
    """The goal list in visiting order from the robot (waypoint ids; tsp.Route is the solver's node order)."""

    ids: list[int]
    points: np.ndarray
    stamps: np.ndarray
    cost: float  # metres, including the return cost when one is configured
    solve_ms: float
    warm: bool = False
    cpu_ms: float = 0.0
    fallback: bool = False


class Planner:
    def __init__(self, params: PlannerParams):
        self.params = params
        self.goals = GoalList(params.max_nodes, params.merge_radius, params.drop_policy, params.merge_growth,
                              params.merge_when_full)
        self.explored = ExploredVoxels()
        self.taboo = TabooRegions()
        self.robot: np.ndarray | None = None
        self.yaw: float | None = None  # the robot's heading, rad (None: not known)
        self.home: np.ndarray | None = None  # the first robot position: the mission start
        self.order: list[int] = []  # ids of the last plan, in visiting order (the warm start)
        self.now = 0.0  # latest message time seen

    def set_params(self, params: PlannerParams) -> tuple[list[int], list[int]]:
        """New parameters at run time; returns the ids merged away and dropped when the bound was lowered."""
        self.params = params
        self.goals.merge_radius, self.goals.drop_policy = params.merge_radius, params.drop_policy
        self.goals.merge_growth, self.goals.merge_when_full = params.merge_growth, params.merge_when_full
        self.goals.max_nodes = params.max_nodes
        return self.goals.enforce_bound(self._head())

    def tick(self, stamp: float) -> None:
        self.now = max(self.now, float(stamp))

    def set_robot(self, position: np.ndarray, yaw: float | None = None) -> None:
        self.robot = np.asarray(position, dtype=float).copy()
        self.yaw = yaw
        if self.home is None:
            self.home = self.robot.copy()
        self.goals.matrix.set_robot(self.robot)

    def add_waypoints(self, points: np.ndarray, utility: np.ndarray, stamp: float) -> tuple[AddResult, dict[str, int]]:
        """Add a validated batch; returns what happened and the count rejected per reason."""
        points = np.asarray(points, dtype=float).reshape(-1, 3)
        utility = np.asarray(utility, dtype=float).ravel()
        finite = np.isfinite(points).all(axis=1) & np.isfinite(utility)
        explored = finite & self.explored.contains(points)
        taboo = finite & ~explored & self.taboo.contains(points, self.now)
        keep = finite & ~explored & ~taboo
        rejected = {"not_finite": int((~finite).sum()), "explored": int(explored.sum()), "taboo": int(taboo.sum())}
        return self.goals.add(points[keep], utility[keep], stamp, protect=self._head()), rejected

    def remove(self, ids) -> list[int]:
        removed = self.goals.remove(ids)
        self.order = [i for i in self.order if i in self.goals]
        return removed

    def update_explored(self, voxel_size: float, voxels: np.ndarray, full: bool) -> list[int]:
        self.explored.update(voxel_size, voxels, full)
        inside = self.explored.contains(self.goals.points())
        return self.remove([w.id for w, hit in zip(self.goals.waypoints(), inside, strict=True) if hit])

    def update_taboo(self, taboo: TabooRegions) -> list[int]:
        """Adopt the supervisor's new list (built, and so checked, by the caller before the clock moves)."""
        self.taboo = taboo
        inside = self.taboo.contains(self.goals.points(), self.now)
        return self.remove([w.id for w, hit in zip(self.goals.waypoints(), inside, strict=True) if hit])

    def cost_matrix(self, waypoints: list[Waypoint]) -> tuple[np.ndarray, np.ndarray]:
        """Metres and the solver's integers; column 0 holds the cost of ending at each node."""
        metres = self.goals.matrix.sub([w.slot for w in waypoints])
        metres[:, 0] = self._return_costs(waypoints)
        metres[0, 1:] += self._turn_costs(waypoints)
        return metres, np.rint(metres * self.params.cost_scale).astype(np.int64)

    def insertion_route(self) -> GoalRoute:
        """The warm start as a route, without a search: the last order, new waypoints inserted where
        they lengthen it least. Valid at once; :meth:`solve` then searches from it."""
        if self.robot is None:
            raise RuntimeError("no robot position yet")
        start = time.perf_counter()
        waypoints, metres, cost, initial = self._warm_start()
        nodes = initial if initial is not None else cheapest_insertion(cost, [], range(1, len(waypoints) + 1))
        return self._route(waypoints, metres, np.array(nodes, dtype=np.int64), (time.perf_counter() - start) * 1e3)

    def solve(self) -> GoalRoute:
        """Re-solve from the robot, warm-started from the last order (receding horizon)."""
        if self.robot is None:
            raise RuntimeError("no robot position yet")
        waypoints, metres, cost, initial = self._warm_start()
        route = solve_receding(cost, self.params, initial)
        return self._route(waypoints, metres, route.order, route.solve_ms, route.warm, route.cpu_ms, route.fallback)

    def _warm_start(self) -> tuple[list[Waypoint], np.ndarray, np.ndarray, list[int] | None]:
        waypoints = self.goals.waypoints()
        node_of = {w.id: k + 1 for k, w in enumerate(waypoints)}
        metres, cost = self.cost_matrix(waypoints)
        kept = [node_of[i] for i in self.order if i in node_of]
        new = sorted(set(node_of.values()) - set(kept))
        return waypoints, metres, cost, cheapest_insertion(cost, kept, new) if kept else None

    def _route(self, waypoints: list[Waypoint], metres: np.ndarray, nodes: np.ndarray, solve_ms: float,
               warm: bool = False, cpu_ms: float = 0.0, fallback: bool = False) -> GoalRoute:
        """Adopt ``nodes`` (solver numbering) as the current order and describe it."""
        chosen = [waypoints[k - 1] for k in nodes]
        self.order = [w.id for w in chosen]
        path = np.concatenate(([0], nodes, [0])).astype(np.int64)
        return GoalRoute(
            ids=self.order,
            points=np.array([w.point for w in chosen]).reshape(-1, 3),
            stamps=np.array([w.stamp for w in chosen], dtype=float),
            cost=float(metres[path[:-1], path[1:]].sum()),
            solve_ms=solve_ms, warm=warm, cpu_ms=cpu_ms, fallback=fallback,
        )

    def _return_costs(self, waypoints: list[Waypoint]) -> np.ndarray:
        if self.params.return_to == "none" or self.params.return_weight == 0:
            return np.zeros(len(waypoints) + 1)
        home = np.zeros(3) if self.params.return_to == "origin" or self.home is None else self.home
        points = np.vstack([self.robot[None, :], *[w.point[None, :] for w in waypoints]])
        costs = self.params.return_weight * np.linalg.norm(points - home, axis=1)
        costs[0] = 0.0  # an empty route ends where it starts
        return costs

    def _turn_costs(self, waypoints: list[Waypoint]) -> np.ndarray:
        """What each first leg adds for turning away from the robot's heading (heading_weight)."""
        if self.params.heading_weight == 0 or self.yaw is None or not waypoints:
            return np.zeros(len(waypoints))
        offset = np.array([w.point[:2] for w in waypoints]) - self.robot[:2]
        turn = np.abs(wrap_angle(np.arctan2(offset[:, 1], offset[:, 0]) - self.yaw))
        return self.params.heading_weight * turn

    def _head(self) -> int | None:
        return self.order[0] if self.order else None
