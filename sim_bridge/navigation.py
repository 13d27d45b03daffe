"""Local navigation stack (the role FALCO plays on the robots): goal in, velocity commands and status out."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas import Header, NavGoal, NavStatus
from schemas.geometry import wrap_angle
from sim_bridge.config import NavSettings, VehicleSettings
from sim_bridge.height_grid import GridPath, HeightGrid
from sim_bridge.vehicle import VehicleState

PROGRESS_STEP = 0.5  # m closer (straight or along the path) that counts as progress
TURN_IN_PLACE = np.deg2rad(50.0)  # heading error beyond which it stops and turns
LOOK_TOLERANCE = np.deg2rad(5.0)  # a look goal is reached within this of its heading
LOOK_GAIN = 3.0  # 1/s, yaw rate per rad of heading error near the end of a look, so it does not overshoot


@dataclass
class ActiveGoal:
    msg: NavGoal
    started: float
    best_distance: float
    best_remaining: float
    last_progress: float
    path: GridPath | None = None
    next_replan: float = 0.0
    next_report: float = 0.0


class Navigator:
    def __init__(self, settings: NavSettings, vehicle: VehicleSettings, start_xy, status_period_s: float = 1.0):
        self.settings = settings
        self.vehicle = vehicle
        self.grid = HeightGrid(settings, vehicle.radius, start_xy)
        self.status_period = status_period_s
        self.goal: ActiveGoal | None = None
        self._statuses: list[NavStatus] = []  # reported since the last take()
        self.results: dict[str, int] = {}
        self.goals = self.goals_behind = 0  # new goals, and those more than 90° off the heading when given

    def take(self) -> list[NavStatus]:
        out, self._statuses = self._statuses, []
        return out

    def _report(self, now: float, goal: NavGoal, state: str, reason: str = "", path=None, remaining=0.0) -> None:
        length = path.length + path.target_gap if path is not None else 0.0
        self._statuses.append(
            NavStatus(header=Header(stamp=now), goal_id=goal.goal_id, state=state, reason=reason,
                      path_length=length, distance_remaining=float(remaining))
        )

    def _finish(self, now: float, state: str, reason: str = "") -> None:
        g = self.goal
        self._report(now, g.msg, state, reason, g.path, self._remaining(g, None) if state != "reached" else 0.0)
        key = state if not reason else f"{state}: {reason}"
        self.results[key] = self.results.get(key, 0) + 1
        self.goal = None

    def set_goal(self, msg: NavGoal, now: float, state: VehicleState) -> None:
        if msg.cancel:
            if self.goal is not None and self.goal.msg.goal_id == msg.goal_id:
                self._finish(now, "failed", "cancelled")
            return
        if self.goal is not None and self.goal.msg.goal_id == msg.goal_id:
            # The same goal again (a restarted supervisor announces the one it had sent): drive on to it;
            # a target that moved is replanned, not a new goal.
            old = self.goal.msg
            if (msg.position, msg.yaw, msg.kind) != (old.position, old.yaw, old.kind):
                self.goal.next_replan = 0.0
            self.goal.msg = msg
            return
        if self.goal is not None:
            self._finish(now, "failed", "preempted")
        self.goals += 1
        bearing = np.arctan2(msg.position.y - state.y, msg.position.x - state.x)
        self.goals_behind += msg.kind == "explore" and abs(float(wrap_angle(bearing - state.yaw))) > np.pi / 2
        d = float(np.hypot(msg.position.x - state.x, msg.position.y - state.y))
        self.goal = ActiveGoal(msg, now, d, np.inf, now)
        self._report(now, msg, "active")

    def add_scan(self, points_world: np.ndarray, state: VehicleState) -> None:
        self.grid.recentre((state.x, state.y))
        self.grid.add(points_world, state.z)
        self._replan_if_blocked()

    def add_hazards(self, points_world: np.ndarray, size: float = 0.0) -> None:
        """Keep-out squares from the semantic layer (mud the LiDAR sees as flat ground); replan across new ones."""
        if self.grid.mark_hazards(np.asarray(points_world, float).reshape(-1, 3)[:, :2], size):
            self._replan_if_blocked()

    def _replan_if_blocked(self) -> None:
        if self.goal is not None and self.goal.path is not None and self._path_blocked(self.goal.path):
            self.goal.next_replan = 0.0

    def on_blocked(self, state: VehicleState) -> None:
        ahead = (state.x + (self.vehicle.radius + 0.1) * np.cos(state.yaw),
                 state.y + (self.vehicle.radius + 0.1) * np.sin(state.yaw))
        self.grid.bump(ahead)
        if self.goal is not None:
            self.goal.next_replan = 0.0

    def _path_blocked(self, path: GridPath) -> bool:
        cost, _ = self.grid.costs()
        cells = path.cells[1:]
        cells = cells[self.grid.inside(cells)]
        return bool(len(cells)) and not np.isfinite(cost[cells[:, 0], cells[:, 1]]).all()

    def _remaining(self, g: ActiveGoal, state: VehicleState | None) -> float:
        if g.path is None:
            return g.best_distance
        if state is None:
            return g.path.length + g.path.target_gap
        xy = g.path.xy
        k = int(np.argmin(np.linalg.norm(xy - (state.x, state.y), axis=1)))
        along = np.linalg.norm(np.diff(xy[k:], axis=0), axis=1).sum()
        return float(np.hypot(xy[k, 0] - state.x, xy[k, 1] - state.y) + along + g.path.target_gap)

    def command(self, state: VehicleState, now: float) -> tuple[float, float]:
        """(speed, yaw rate) towards the active goal; status changes wait for ``take()``."""
        g = self.goal
        if g is None:
            return 0.0, 0.0
        if g.msg.kind == "look":
            return self._look(g, state, now)
        goal = g.msg.position
        d = float(np.hypot(goal.x - state.x, goal.y - state.y))
        if d <= self.settings.goal_tolerance:
            if abs(goal.z - state.z) <= self.settings.level_tolerance:
                self._finish(now, "reached")
            else:
                self._finish(now, "failed", "goal on another level")
            return 0.0, 0.0
        if now >= g.next_replan:
            g.path = self.grid.plan((state.x, state.y), (goal.x, goal.y), self.settings.goal_tolerance)
            g.next_replan = now + self.settings.replan_period_s
            if g.path is None:
                self._finish(now, "failed", "no path")
                return 0.0, 0.0
        remaining = self._remaining(g, state)
        if d < g.best_distance - PROGRESS_STEP or remaining < g.best_remaining - PROGRESS_STEP:
            g.best_distance, g.best_remaining = min(g.best_distance, d), min(g.best_remaining, remaining)
            g.last_progress = now
        if now - g.last_progress > self.settings.progress_timeout_s:
            self._finish(now, "failed", "no progress")
            return 0.0, 0.0
        if now >= g.next_report:
            self._report(now, g.msg, "active", path=g.path, remaining=remaining)
            g.next_report = now + self.status_period
        return self._pursue(g.path, state, d)

    def _in_the_clear(self, a, b) -> bool:
        """The straight move from ``a`` to ``b`` keeps the vehicle's radius off every known obstacle."""
        _, clearance = self.grid.costs()
        n = max(2, int(np.ceil(np.hypot(b[0] - a[0], b[1] - a[1]) / (self.grid.cell / 2))))
        cells = self.grid.to_index(np.linspace(a, b, n))
        cells = cells[self.grid.inside(cells)]
        return bool(np.all(clearance[cells[:, 0], cells[:, 1]] >= self.vehicle.radius))

    def _look(self, g: ActiveGoal, state: VehicleState, now: float) -> tuple[float, float]:
        """Turn in place to the goal's heading (a look around: the camera sees only ahead)."""
        if g.msg.yaw is None:
            self._finish(now, "failed", "look goal without yaw")
            return 0.0, 0.0
        alpha = float(wrap_angle(g.msg.yaw - state.yaw))
        if abs(alpha) <= LOOK_TOLERANCE:
            self._finish(now, "reached")
            return 0.0, 0.0
        if now - g.started > self.settings.progress_timeout_s:
            self._finish(now, "failed", "no progress")
            return 0.0, 0.0
        w_max = np.deg2rad(self.vehicle.max_yaw_rate_deg)
        return 0.0, float(np.clip(LOOK_GAIN * alpha, -w_max, w_max))

    def _pursue(self, path: GridPath, state: VehicleState, goal_distance: float) -> tuple[float, float]:
        """Pure pursuit on the lookahead point; turn in place when it lies well off the heading."""
        xy = path.xy
        k = int(np.argmin(np.linalg.norm(xy - (state.x, state.y), axis=1)))
        ahead = np.nonzero(np.linalg.norm(xy[k:] - (state.x, state.y), axis=1) >= self.settings.lookahead_m)[0]
        t = k + ahead[0] if len(ahead) else len(xy) - 1  # the last cell is within tolerance of the goal
        while t > k + 1 and not self._in_the_clear((state.x, state.y), xy[t]):
            t -= 1  # a lookahead point past a corner (a door jamb) would cut it: follow the path closer
        target = xy[t]
        dx, dy = target[0] - state.x, target[1] - state.y
        alpha = float(wrap_angle(np.arctan2(dy, dx) - state.yaw))
        w_max = np.deg2rad(self.vehicle.max_yaw_rate_deg)
        if abs(alpha) > TURN_IN_PLACE:
            return 0.0, float(np.sign(alpha) * w_max)
        look = max(np.hypot(dx, dy), 1e-3)
        curvature = 2 * np.sin(alpha) / look
        stop_distance = max(goal_distance - 0.5 * self.settings.goal_tolerance, 0.0)
        v = min(self.vehicle.max_speed, np.sqrt(2 * self.vehicle.max_accel * 0.5 * stop_distance) + 0.2)
        v *= max(np.cos(alpha), 0.3)
        if abs(curvature) * v > w_max:
            v = w_max / abs(curvature)
        return float(v), float(np.clip(curvature * v, -w_max, w_max))
