"""Ground vehicle: a forward-only unicycle that follows the terrain, stops at obstacles and suffers in mud."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from schemas.classes import CLASS_ID
from schemas.geometry import wrap_angle
from sim_bridge import embree
from sim_bridge.config import VehicleSettings
from sim_bridge.world import World

MUD = CLASS_ID["mud"]
CONTACT_SEPARATION = 0.5  # m between two places of contact for them to count as two collisions
CEILING_MARGIN = 0.3  # m above the highest reachable step: where ground probes start, under any ceiling


@dataclass
class MoveProbe:
    ok: np.ndarray  # (N,) bool: the move is allowed
    z: np.ndarray  # (N,) ground height at the end
    cls: np.ndarray  # (N,) class under the end point
    collided: np.ndarray  # (N,) bool: something stands in the way


def probe_moves(world: World, start: np.ndarray, end_xy: np.ndarray, s: VehicleSettings) -> MoveProbe:
    """Can the vehicle go from each start (x, y, ground z) to end (x, y)? Vectorised over N moves.

    Terrain: the ground at the end is found below the start within reach; it may rise or fall by at most
    max(max_step, distance · tan(max_slope)) (no climbing walls, no driving off ledges), and the ground
    under the footprint's front and rear edges at the end may not be steeper than max_slope.
    Obstacles: rays parallel to the terrain at probe_heights, from the centre and both sides of the
    footprint, as long as the move plus the radius."""
    start = np.ascontiguousarray(start, dtype=np.float64).reshape(-1, 3)
    end_xy = np.ascontiguousarray(end_xy, dtype=np.float64).reshape(-1, 2)
    ok, z, cls, collided = _probe(world.scene.handle, world._offset, world.face_class, start, end_xy, s.radius,
                                  s.max_step, np.tan(np.deg2rad(s.max_slope_deg)),
                                  np.asarray(s.probe_heights, np.float64), np.array([-0.9, 0.0, 0.9]) * s.radius)
    return MoveProbe(ok, z, cls, collided)


@njit(cache=True, nogil=True)
def _probe(scene, offset, face_class, start, end_xy, radius, max_step, tan_slope, heights, lateral):
    """probe_moves in one compiled pass (a vehicle step is one move: numpy's per-call cost dominated it)."""
    n = len(start)
    heading, dist = np.empty((n, 2)), np.empty(n)
    ground_o, down = np.empty((3 * n, 3), np.float32), np.zeros((3 * n, 3), np.float32)
    down[:, 2] = -1.0
    reach = np.empty(n)
    for m in range(n):
        dx, dy = end_xy[m, 0] - start[m, 0], end_xy[m, 1] - start[m, 1]
        dist[m] = np.sqrt(dx * dx + dy * dy)
        heading[m, 0], heading[m, 1] = dx / max(dist[m], 1e-12), dy / max(dist[m], 1e-12)
        reach[m] = start[m, 2] + max(max_step, dist[m] * tan_slope) + radius * tan_slope + CEILING_MARGIN
        for k, along in enumerate((0.0, radius, -radius)):  # the end, the footprint's front and rear edges
            ground_o[k * n + m, 0] = end_xy[m, 0] + along * heading[m, 0] - offset[0]
            ground_o[k * n + m, 1] = end_xy[m, 1] + along * heading[m, 1] - offset[1]
            ground_o[k * n + m, 2] = reach[m] - offset[2]
    ranges, faces = np.empty(3 * n, np.float32), np.empty(3 * n, np.int32)
    embree.cast_into(scene, ground_o, down, np.full(1, embree.FAR), np.arange(3 * n), ranges, faces)
    ok, z_end, cls = np.empty(n, np.bool_), np.empty(n), np.empty(n, np.uint8)
    n_rays = len(lateral) * len(heights)
    ray_o, ray_d = np.empty((n * n_rays, 3), np.float32), np.empty((n * n_rays, 3), np.float32)
    limit = np.empty(n * n_rays, np.float32)
    moving = np.nonzero(dist > 1e-9)[0]
    for m in range(n):
        z = reach[m] - np.float64(ranges[m])
        front, rear = reach[m] - np.float64(ranges[n + m]), reach[m] - np.float64(ranges[2 * n + m])
        cls[m] = face_class[faces[m]] if faces[m] >= 0 else 0
        ok[m] = np.isfinite(z) and abs(z - start[m, 2]) <= max(max_step, dist[m] * tan_slope)
        if np.isfinite(front) and np.isfinite(rear) and abs(front - rear) > 2 * radius * tan_slope:
            ok[m] = False
        z_end[m] = z if ok[m] else start[m, 2]
    for r, m in enumerate(moving):  # rays (move, lateral offset, height), parallel to the terrain
        slope = (z_end[m] - start[m, 2]) / dist[m]
        norm = np.sqrt(heading[m, 0] ** 2 + heading[m, 1] ** 2 + slope**2)
        for li in range(len(lateral)):
            for hi in range(len(heights)):
                k = (r * len(lateral) + li) * len(heights) + hi
                ray_o[k, 0] = start[m, 0] - lateral[li] * heading[m, 1] - offset[0]
                ray_o[k, 1] = start[m, 1] + lateral[li] * heading[m, 0] - offset[1]
                ray_o[k, 2] = start[m, 2] + heights[hi] - offset[2]
                ray_d[k, 0], ray_d[k, 1], ray_d[k, 2] = heading[m, 0] / norm, heading[m, 1] / norm, slope / norm
                limit[k] = (dist[m] + radius) * norm
    hits, _ = np.empty(len(limit), np.float32), np.empty(len(limit), np.int32)
    embree.cast_into(scene, ray_o, ray_d, limit, np.arange(len(moving) * n_rays), hits, _)
    collided = np.zeros(n, np.bool_)
    for r, m in enumerate(moving):
        collided[m] = np.isfinite(hits[r * n_rays : (r + 1) * n_rays]).any()
        ok[m] = ok[m] and not collided[m]
    return ok, z_end, cls, collided


def ground_at_spawn(world: World, x: float, y: float) -> float:
    """The lowest surface at (x, y), seen from below the world: under roofs and ceilings, not on them."""
    below = world.bounds[0, 2] - 1.0
    ranges, _ = world.cast(np.array([x, y, below]), np.float32([[0.0, 0.0, 1.0]]))
    if not np.isfinite(ranges[0]):
        raise ValueError(f"{world.name}: no ground under ({x:.2f}, {y:.2f})")
    return float(below + ranges[0])


def _clip(x: float, lo: float, hi: float) -> float:
    """np.clip for one float, without numpy's per-call cost (three per step)."""
    return float(min(max(x, lo), hi))


@dataclass
class VehicleState:
    x: float
    y: float
    z: float
    yaw: float
    v: float = 0.0
    yaw_rate: float = 0.0
    cls: int = 0  # class under the vehicle


class Vehicle:
    """Commands are limited (speed, yaw rate, acceleration), then the move is probed against the world."""

    def __init__(self, world: World, settings: VehicleSettings, x: float, y: float, yaw: float):
        self.world = world
        self.settings = settings
        z = ground_at_spawn(world, x, y)
        _, cls = world.surface_below([[x, y]], z + 0.05)
        self.state = VehicleState(x, y, z, yaw, cls=int(cls[0]))
        self.collisions = 0
        self.stuck_events = 0
        self.stuck_left = 0.0
        self.blocked = False
        self._contact_at: np.ndarray | None = None

    def _contact(self) -> None:
        """Count a collision once per place: pushing on against the same obstacle is one collision."""
        here = np.array([self.state.x, self.state.y])
        if self._contact_at is None or np.linalg.norm(here - self._contact_at) > CONTACT_SEPARATION:
            self.collisions += 1
        self._contact_at = here
        self.blocked = True

    @property
    def stuck(self) -> bool:
        return self.stuck_left > 0

    def step(self, v_cmd: float, yaw_rate_cmd: float, dt: float) -> VehicleState:
        s, st = self.settings, self.state
        if self.stuck:
            self.stuck_left = max(0.0, self.stuck_left - dt)
            st.v, st.yaw_rate = 0.0, 0.0
            return st
        v_max = s.max_speed * (s.mud_speed_factor if st.cls == MUD else 1.0)
        target = _clip(v_cmd, 0.0, v_max)
        dv = _clip(target - st.v, -s.max_accel * dt, s.max_accel * dt)
        v = min(max(0.0, st.v + dv), v_max)  # mud drags the speed down at once, beyond the braking limit
        w_max = np.deg2rad(s.max_yaw_rate_deg)
        w = _clip(yaw_rate_cmd, -w_max, w_max)
        heading = st.yaw + w * dt / 2
        end = np.array([[st.x + v * dt * np.cos(heading), st.y + v * dt * np.sin(heading)]])
        st.yaw = float(wrap_angle(st.yaw + w * dt))
        st.yaw_rate = w
        if v * dt <= 1e-9:
            st.v, self.blocked = v, False
            return st
        probe = probe_moves(self.world, np.array([[st.x, st.y, st.z]]), end, s)
        if not probe.ok[0]:
            self._contact()
            st.v = 0.0
            return st
        was_mud = st.cls == MUD
        self.blocked = False
        st.x, st.y, st.z, st.v, st.cls = float(end[0, 0]), float(end[0, 1]), float(probe.z[0]), v, int(probe.cls[0])
        if st.cls == MUD and not was_mud and s.mud_mode == "stuck":
            self.stuck_events += 1
            self.stuck_left = s.stuck_duration_s
            st.v = 0.0
        return st
