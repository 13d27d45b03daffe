"""The simulator core: one physics step at a time, returning what to publish. No bus here."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from schemas import (
    CameraInfo,
    DepthImage,
    HazardPoints,
    Header,
    LabelImage,
    Message,
    NavGoal,
    Odometry,
    PointCloud,
    Pose,
    PoseStamped,
    RgbImage,
    SimClock,
    Vector3,
)
from schemas.classes import CLASSES
from schemas.keys import (
    CAMERA_INFO,
    CLOCK,
    DEPTH,
    LABELS_GT,
    LIDAR,
    METRICS,
    NAV_STATUS,
    POSE_GT,
    RGB,
    WHEEL_ODOM,
    Topic,
)
from sim_bridge.config import SimConfig
from sim_bridge.metrics import MetricsTracker, explorable_volume
from sim_bridge.navigation import Navigator
from sim_bridge.sensors import Camera, Lidar, base_matrix
from sim_bridge.track import Track, WheelOdometer
from sim_bridge.vehicle import Vehicle
from sim_bridge.world import World

Outgoing = list[tuple[Topic, Message]]
# What ``step`` publishes on a sensor stream: the simulator's own samples, which no handler of a message
# publishes (a lock-stepped step may hand them to a service ahead of their place, sim_bridge.lockstep)
STEP_SENSORS = (POSE_GT, WHEEL_ODOM, LIDAR, CAMERA_INFO, RGB, DEPTH, LABELS_GT, CLOCK)
EPS = 1e-9
log = logging.getLogger("sge.sim_bridge")


def load(config: SimConfig) -> World:
    from sim_bridge.worlds import load_world

    return load_world(config.world, seed=config.seed)


class _Schedule:
    """Sensor times on a fixed grid from an offset; due at the first physics step at or after each."""

    def __init__(self, rate_hz: float, offset: float):
        self.period = 1.0 / rate_hz
        self.next = offset if offset > EPS else self.period  # the first step is at dt, not at 0

    def due(self, now: float) -> bool:
        if now + EPS < self.next:
            return False
        while self.next <= now + EPS:
            self.next += self.period
        return True


class Simulator:
    def __init__(self, config: SimConfig, world: World | None = None):
        self.config = c = config
        self.world = world if world is not None else load(config)
        lidar_seed, camera_seed, wheel_seed = np.random.SeedSequence(c.seed).spawn(3)
        self.lidar_rng, self.camera_rng = np.random.default_rng(lidar_seed), np.random.default_rng(camera_seed)
        x, y, yaw = self.world.spawn
        self.vehicle = Vehicle(self.world, c.vehicle, x, y, yaw)
        st = self.vehicle.state
        self.track = Track()
        self.track.add(0.0, st.x, st.y, st.z, st.yaw)
        self.wheel = WheelOdometer(c.wheel_odometry, np.random.default_rng(wheel_seed), st.x, st.y, st.z, st.yaw)
        self.odom_T_world = np.eye(4)  # the odometry frame's error; identity until an estimate arrives
        self.lidar = Lidar(c.lidar)
        self.camera = Camera(c.camera)
        self.nav = Navigator(c.nav, c.vehicle, (x, y), 1.0 / c.nav_status_rate_hz)
        explorable = 0.0
        if c.explorable_volume:
            explorable = explorable_volume(self.world, c.lidar, c.vehicle, c.cache_dir, c.explorable_spacing_m)
        self.metrics = MetricsTracker(self.world.name, explorable, self.world.bounds)
        self.time = 0.0
        self.steps = 0
        self.seq: dict[str, int] = {}
        self._lidar_due = _Schedule(c.lidar.rate_hz, c.lidar.offset_s)
        self._camera_due = _Schedule(c.camera.rate_hz, c.camera.offset_s)
        self._metrics_due = _Schedule(c.metrics_rate_hz, 0.0)
        self._results_due = _Schedule(1.0 / c.results_period_s, c.results_period_s)
        st = self.vehicle.state
        self.metrics.on_pose(0.0, (st.x, st.y, st.z), st.yaw, st.v, st.cls)

    @property
    def finished(self) -> bool:
        return self.config.max_sim_time > 0 and self.time >= self.config.max_sim_time - EPS

    def header(self, frame: str, stamp: float | None = None) -> Header:
        n = self.seq.get(frame, 0)
        self.seq[frame] = n + 1
        return Header(stamp=self.time if stamp is None else stamp, frame_id=frame, seq=n)

    def world_T_base(self) -> np.ndarray:
        st = self.vehicle.state
        return base_matrix(st.x, st.y, st.z, st.yaw)

    def reconfigure(self, config: SimConfig) -> list[str]:
        """Apply a run-time configuration; returns the changed fields that only a restart applies."""
        old, self.config = self.config, config
        self.vehicle.settings = config.vehicle
        self.nav.settings, self.nav.vehicle = config.nav, config.vehicle
        if config.lidar != old.lidar:
            self.lidar = Lidar(config.lidar)
            self._lidar_due = _Schedule(config.lidar.rate_hz, self.time + 1.0 / config.lidar.rate_hz)
        if config.camera != old.camera:
            self.camera = Camera(config.camera)
            self._camera_due = _Schedule(config.camera.rate_hz, self.time + 1.0 / config.camera.rate_hz)
        fixed = ("world", "seed", "physics_dt", "real_time_factor", "cache_dir", "explorable_volume",
                 "explorable_spacing_m")
        return [k for k in fixed if getattr(config, k) != getattr(old, k)] + (
            ["nav.window_m/cell_m"] if (config.nav.window_m, config.nav.cell_m) != (old.nav.window_m, old.nav.cell_m) else [])

    def on_goal(self, goal: NavGoal) -> Outgoing:
        world = self._to_world(goal.position.array().reshape(1, 3))[0]
        update = {"position": Vector3(x=world[0], y=world[1], z=world[2])}
        if goal.yaw is not None:
            update["yaw"] = goal.yaw - float(np.arctan2(self.odom_T_world[1, 0], self.odom_T_world[0, 0]))
        goal = goal.model_copy(update=update)
        self.nav.set_goal(goal, self.time, self.vehicle.state)
        return self._drain_status()

    def on_hazards(self, msg: HazardPoints) -> None:
        self.nav.add_hazards(self._to_world(msg.points), msg.cell)

    def on_odometry(self, msg: Odometry) -> None:
        """The robot's own estimate: goals and hazards come in its frame, and the navigation stack
        drives to where the estimate puts them, as a real one does."""
        x, y, z, yaw = self.track.at(np.array([msg.stamp]))[0]
        self.odom_T_world = msg.pose.matrix() @ np.linalg.inv(base_matrix(x, y, z, yaw))

    def _to_world(self, points: np.ndarray) -> np.ndarray:
        if not self.config.odometry_frame:
            return np.asarray(points, float).reshape(-1, 3)
        world_T_odom = np.linalg.inv(self.odom_T_world)
        return np.asarray(points, float).reshape(-1, 3) @ world_T_odom[:3, :3].T + world_T_odom[:3, 3]

    def step(self) -> Outgoing:
        """Advance one physics step: drive, then publish pose, then any sensor due at this stamp."""
        dt = self.config.physics_dt
        v, w = self.nav.command(self.vehicle.state, self.time)
        blocked_before = self.vehicle.blocked
        st = self.vehicle.step(v, w, dt)
        if self.vehicle.blocked and not blocked_before:
            self.nav.on_blocked(st)
        self.steps += 1
        self.time = self.steps * dt
        self.metrics.on_pose(self.time, (st.x, st.y, st.z), st.yaw, st.v, st.cls)
        self.track.add(self.time, st.x, st.y, st.z, st.yaw)
        out: Outgoing = [(POSE_GT, PoseStamped(header=self.header("world"), pose=Pose.planar(st.x, st.y, st.z, st.yaw)))]
        if self.config.wheel_odometry.enabled:
            out.append((WHEEL_ODOM, self._wheel_odometry()))
        if self._lidar_due.due(self.time):
            out.append((LIDAR, self._scan()))
        if self.config.camera_enabled and self._camera_due.due(self.time):
            out += self._frame()
        out += self._drain_status()
        if self._metrics_due.due(self.time):
            out.append((METRICS, self.snapshot()))
        # Last: a service that has this step's clock has every sensor message of the step before it.
        out.append((CLOCK, SimClock(header=self.header("sim"), real_time_factor=self.config.real_time_factor)))
        if self._results_due.due(self.time) or self.finished:
            self.write_results()
        return out

    def _drain_status(self) -> Outgoing:
        out = [(NAV_STATUS, s) for s in self.nav.take()]
        return out

    def _wheel_odometry(self) -> Odometry:
        x, y, z, yaw = self.wheel.step(*self.track.samples[-1][1:])
        return Odometry(header=self.header("wheel_odom"), pose=Pose.planar(x, y, z, yaw))

    def _scan(self) -> PointCloud:
        """Distorted: the sweep that ends now, each column from its own pose, stamped at its start with each
        point's time after it. Otherwise the whole sweep from the pose now, stamped now."""
        if self.config.lidar.motion_distortion:
            start = self.time - self.lidar.period
            scan = self.lidar.sweep(self.world, self.track.at(start + self.lidar.column_time), self.lidar_rng)
            header, time = self.header("lidar", start), scan.time
        else:
            scan = self.lidar.scan(self.world, self.world_T_base(), self.lidar_rng)
            header, time = self.header("lidar"), None
        self.metrics.add_returns(scan.world)
        self.nav.add_scan(scan.world, self.vehicle.state)
        return PointCloud(header=header, xyz=scan.points, time=time, sensor_pose=self.lidar.mount)

    def _frame(self) -> Outgoing:
        frame = self.camera.render(self.world, self.world_T_base(), self.camera_rng)
        header = self.header("camera")
        return [
            (CAMERA_INFO, self.camera_info(header)),
            (RGB, RgbImage(header=header, data=frame.rgb)),
            (DEPTH, DepthImage(header=header, data=frame.depth)),
            (LABELS_GT, LabelImage(header=header, data=frame.labels, classes=list(CLASSES))),
        ]

    def camera_info(self, header: Header) -> CameraInfo:
        cam, s = self.camera, self.config.camera
        return CameraInfo(header=header, width=s.width, height=s.height, fx=cam.fx, fy=cam.fy, cx=cam.cx, cy=cam.cy,
                          depth_min=s.depth_min, depth_max=s.depth_max, mount=cam.mount)

    def snapshot(self):
        nav = self.nav
        return self.metrics.snapshot(self.time, self.vehicle.stuck_events, self.vehicle.collisions, goals=nav.goals,
                                     goals_behind=nav.goals_behind)

    def write_results(self, folder: str | Path | None = None) -> Path:
        path = Path(folder or self.config.results_dir)
        extra = {"seed": self.config.seed, "sim_time": self.time, "nav_results": dict(self.nav.results),
                 "nav_escapes": self.nav.grid.escapes}
        self.metrics.write(path, self.snapshot(), extra)
        return path
