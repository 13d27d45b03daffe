"""The vehicle's recent poses (for casting a sweep along the motion) and its wheel odometry."""

from __future__ import annotations

from collections import deque

import numpy as np

from schemas.geometry import wrap_angle
from sim_bridge.config import WheelOdometrySettings


class Track:
    """(t, x, y, z, yaw) of the last physics steps; poses between them are interpolated."""

    def __init__(self, size: int = 64):
        self.samples: deque[tuple[float, float, float, float, float]] = deque(maxlen=size)

    def add(self, t: float, x: float, y: float, z: float, yaw: float) -> None:
        self.samples.append((t, x, y, z, yaw))

    def at(self, times: np.ndarray) -> np.ndarray:
        """(len(times), 4) x, y, z, yaw; times outside the kept steps take the nearest one."""
        h = np.array(self.samples)
        yaw = np.unwrap(h[:, 4])
        return np.column_stack([np.interp(times, h[:, 0], h[:, k]) for k in (1, 2, 3)] + [np.interp(times, h[:, 0], yaw)])


class WheelOdometer:
    """Integrates each step's true distance and turn with a base's errors: a constant scale error
    (tyre radius, track width) and per-step slip noise, so it drifts as a real base's does."""

    def __init__(self, settings: WheelOdometrySettings, rng: np.random.Generator, x: float, y: float, z: float,
                 yaw: float):
        self.settings, self.rng = settings, rng
        self.pose = np.array([x, y, z, yaw], float)
        self._last = self.pose.copy()  # the true pose of the last step

    def step(self, x: float, y: float, z: float, yaw: float) -> np.ndarray:
        true = np.array([x, y, z, yaw], float)
        s = self.settings
        d = true[:3] - self._last[:3]
        heading = np.arctan2(d[1], d[0]) - self._last[3]
        forward = np.hypot(d[0], d[1]) * (1 + s.scale_error + s.slip_sigma * self.rng.standard_normal())
        turn = wrap_angle(true[3] - self._last[3])
        turn = turn * (1 + s.yaw_scale_error) + np.deg2rad(s.yaw_sigma_deg) * self.rng.standard_normal()
        direction = self.pose[3] + heading
        self.pose += (forward * np.cos(direction), forward * np.sin(direction), 0.0, turn)  # planar, as wheels are
        self._last = true
        return self.pose.copy()
