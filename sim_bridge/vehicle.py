"""Ground vehicle: a forward-only unicycle that follows the terrain, stops at obstacles and suffers in mud."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from schemas.classes import CLASS_ID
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
    start = np.asarray(start, float).reshape(-1, 3)
    end_xy = np.asarray(end_xy, float).reshape(-1, 2)
    n = len(start)
    delta = end_xy - start[:, :2]
    dist = np.linalg.norm(delta, axis=1)
    heading = delta / np.maximum(dist, 1e-12)[:, None]
    tan_slope = np.tan(np.deg2rad(s.max_slope_deg))
    allowed = np.maximum(s.max_step, dist * tan_slope)
    reach = start[:, 2] + allowed + s.radius * tan_slope + CEILING_MARGIN
    probes = np.concatenate([end_xy, end_xy + s.radius * heading, end_xy - s.radius * heading])
    z, cls = world.surface_below(probes, np.tile(reach, 3))
    z_end, z_front, z_rear = z[:n], z[n : 2 * n], z[2 * n :]
    with np.errstate(invalid="ignore"):
        terrain_ok = np.isfinite(z_end) & (np.abs(z_end - start[:, 2]) <= allowed)
        steep = np.isfinite(z_front) & np.isfinite(z_rear) & (np.abs(z_front - z_rear) > 2 * s.radius * tan_slope)
    terrain_ok &= ~steep
    z_end = np.where(terrain_ok, z_end, start[:, 2])
    collided = _obstacle_ahead(world, start, delta, dist, z_end, s)
    return MoveProbe(terrain_ok & ~collided, z_end, cls[:n], collided)


def _obstacle_ahead(world, start, delta, dist, z_end, s: VehicleSettings) -> np.ndarray:
    moving = dist > 1e-9
    collided = np.zeros(len(start), bool)
    if not moving.any():
        return collided
    idx = np.nonzero(moving)[0]
    heading = delta[idx] / dist[idx, None]
    side = np.column_stack([-heading[:, 1], heading[:, 0]])
    slope = (z_end[idx] - start[idx, 2]) / dist[idx]
    dirs = np.column_stack([heading, slope])
    length = (dist[idx] + s.radius) * np.linalg.norm(dirs, axis=1)
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    lateral = np.array([-0.9, 0.0, 0.9]) * s.radius
    heights = np.asarray(s.probe_heights, float)
    # rays indexed (move, lateral offset, height)
    origins = np.empty((len(idx), 3, len(heights), 3))
    origins[..., :2] = (start[idx, None, :2] + lateral[None, :, None] * side[:, None, :])[:, :, None, :]
    origins[..., 2] = (start[idx, 2, None] + heights[None, :])[:, None, :]
    dirs_all = np.empty_like(origins)
    dirs_all[:] = dirs[:, None, None, :]
    ranges, _ = world.cast(origins.reshape(-1, 3), dirs_all.reshape(-1, 3),
                           np.repeat(length, 3 * len(heights)).astype(np.float32))
    collided[idx] = np.isfinite(ranges).reshape(len(idx), -1).any(axis=1)
    return collided


def ground_at_spawn(world: World, x: float, y: float) -> float:
    """The lowest surface at (x, y), seen from below the world: under roofs and ceilings, not on them."""
    below = world.bounds[0, 2] - 1.0
    ranges, _ = world.cast(np.array([x, y, below]), np.float32([[0.0, 0.0, 1.0]]))
    if not np.isfinite(ranges[0]):
        raise ValueError(f"{world.name}: no ground under ({x:.2f}, {y:.2f})")
    return float(below + ranges[0])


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
        target = float(np.clip(v_cmd, 0.0, v_max))
        dv = float(np.clip(target - st.v, -s.max_accel * dt, s.max_accel * dt))
        v = min(max(0.0, st.v + dv), v_max)  # mud drags the speed down at once, beyond the braking limit
        w_max = np.deg2rad(s.max_yaw_rate_deg)
        w = float(np.clip(yaw_rate_cmd, -w_max, w_max))
        heading = st.yaw + w * dt / 2
        end = np.array([[st.x + v * dt * np.cos(heading), st.y + v * dt * np.sin(heading)]])
        st.yaw = float(np.angle(np.exp(1j * (st.yaw + w * dt))))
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
