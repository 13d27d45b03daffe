"""LiDAR odometry with the kiss_icp package: sweep checks, deskew, ground cut, motion prior, ICP, the
ground's height and tilt, health.

kiss_icp estimates the sensor's pose at the end of each sweep (its deskew moves every point there);
here that pose is carried into the odometry frame (the robot's start pose) and to base_link."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from kiss_icp.config import KISSConfig
from kiss_icp.kiss_icp import KissICP
from kiss_icp.preprocess import Preprocessor
from kiss_icp.registration import Registration
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from schemas import Pose
from services.odometry.config import OdometryConfig
from services.odometry.core import BadSweep, check_times
from services.odometry.ground import GroundPlanes

NORMAL_NEIGHBOURS = 8
NORMAL_SAMPLES = 256  # normals enough to see a corridor's spread, at a cost that does not grow with the sweep
JUMP_MARGIN_M = 0.5
GROUND_STRIDE = 4  # every 4th ground point to the ground's planes: they are many, and alike
GROUND_RANGE_M = 10.0  # and only near ones: a small pitch error lifts or lowers the far ground, and it adds up


@dataclass
class Estimate:
    stamp: float  # the sweep's end: the time of the pose and of the deskewed points
    odom_T_base: np.ndarray
    odom_T_sensor: np.ndarray
    points: np.ndarray  # (N, 3) float32, the deskewed sweep in the odometry frame
    flags: list[str] = field(default_factory=list)


def kiss_config(config: OdometryConfig) -> KISSConfig:
    k = config.kiss
    out = KISSConfig()
    out.data.max_range, out.data.min_range = k.max_range, k.min_range
    out.data.deskew = False  # done here, on the whole sweep, before the ground is cut
    out.mapping.voxel_size = k.voxel_size if k.voxel_size is not None else k.max_range / 100.0
    out.mapping.max_points_per_voxel = k.max_points_per_voxel
    out.registration.convergence_criterion = k.convergence_criterion
    out.registration.max_num_iterations = k.max_iterations
    out.registration.max_num_threads = k.max_threads
    return out


def valid_sweep(xyz: np.ndarray, times: np.ndarray | None, config: OdometryConfig) -> tuple[np.ndarray, np.ndarray]:
    """Finite points within range, with their times; raises BadSweep for a sweep that cannot be used
    (kiss_icp aborts the process on a sweep whose points all have one time; one absurd time would put
    the sweep's end, and so every later sweep, out of order)."""
    if len(xyz) == 0:
        raise BadSweep("empty", "the sweep has no points")
    if times is None:
        raise BadSweep("no_point_times", "the sweep has no per-point times (deskewing needs them)")
    check_times(times, len(xyz), config.max_sweep_s)
    xyz = xyz.astype(np.float64)  # float32 squares of absurd coordinates overflow
    r2 = np.einsum("ij,ij->i", xyz, xyz)
    keep = np.isfinite(r2) & (r2 > config.kiss.min_range**2) & (r2 < config.kiss.max_range**2)
    if keep.sum() < config.health.min_points:
        raise BadSweep("too_few_points", f"{int(keep.sum())} finite points within range, "
                                             f"registration needs {config.health.min_points}")
    xyz, times = xyz.compress(keep, axis=0), times[keep].astype(np.float64)  # compress: faster than [keep] on rows
    if np.ptp(times) <= 0:
        raise BadSweep("constant_time", "every point of the sweep has the same time")
    return xyz, times


def weakest_horizontal(points: np.ndarray) -> float:
    """Weakest over strongest horizontal constraint of a cloud's surfaces (their normals' spread in x, y):
    near 0 in a straight corridor, where one direction along the floor is fixed by nothing."""
    if len(points) <= NORMAL_NEIGHBOURS:
        return 0.0
    samples = points[:: max(1, len(points) // NORMAL_SAMPLES)]
    _, idx = cKDTree(points).query(samples, NORMAL_NEIGHBOURS)
    local = points[idx] - points[idx].mean(axis=1, keepdims=True)
    _, vectors = np.linalg.eigh(np.einsum("nki,nkj->nij", local, local))
    normals_xy = vectors[:, :2, 0]  # smallest eigenvalue's vector: the surface normal
    values = np.linalg.eigvalsh(normals_xy.T @ normals_xy)
    return float(values[0] / values[1]) if values[1] > 0 else 0.0


class LidarOdometry:
    def __init__(self, config: OdometryConfig):
        self.config = config
        k = config.kiss
        self.deskewer = Preprocessor(k.max_range, k.min_range, k.deskew, k.max_threads)
        self.reset(Pose.planar(*config.initial_pose).matrix())

    def reset(self, odom_T_base: np.ndarray) -> None:
        """Forget the map; the next sweep's end is at this pose."""
        self.kiss = KissICP(kiss_config(self.config))
        k = self.config.kiss
        self.icp = {False: self.kiss.registration,  # from kiss_icp's constant velocity
                    True: Registration(k.prior_iterations, k.convergence_criterion, k.max_threads)}  # from the wheels
        self.origin = odom_T_base  # base pose of the first sweep's end
        cell = self.config.ground_cell_m
        self.ground = GroundPlanes(cell) if cell is not None and self.config.ground_clearance_m is not None else None
        self.last: Estimate | None = None

    def register(self, stamp: float, xyz: np.ndarray, times: np.ndarray | None, base_T_sensor: np.ndarray,
                 prior: np.ndarray | None = None) -> Estimate:
        """One sweep (points in the sensor frame, times after ``stamp``); ``prior``: the base's motion
        since the last sweep's end (wheel odometry), else kiss_icp's constant velocity."""
        xyz, times = valid_sweep(xyz, times, self.config)
        end = stamp + float(times.max())
        if self.last is not None and end <= self.last.stamp:
            raise BadSweep("old_stamp", f"sweep ends at {end:.3f} s, not after the last one ({self.last.stamp:.3f} s)")
        flags = []
        wheel = prior is not None and self.last is not None
        if wheel:
            self.kiss.last_delta = np.linalg.inv(base_T_sensor) @ prior @ base_T_sensor
            flags.append("wheel_prior")
        deskewed = self.deskewer.preprocess(xyz, times, self.kiss.last_delta)
        height = deskewed @ base_T_sensor[2, :3] + base_T_sensor[2, 3]  # above base_link, on the ground
        clearance = self.config.ground_clearance_m
        if clearance is None:
            structure = deskewed
        else:
            keep = height > clearance
            if self.config.ground_stride:  # and every n-th ground point: the ground fixes height, roll, pitch
                keep[:: self.config.ground_stride] = True
            structure = deskewed.compress(keep, axis=0)
        source, downsampled = self.kiss.voxelize(structure) if len(structure) else (structure, structure)
        if len(source) >= self.config.health.min_points:
            sensor_pose = self._align(source, wheel)
        else:  # too little to register: the prior's motion, the map left as it is
            flags.append("few_points")
            sensor_pose, downsampled = self.kiss.last_pose @ self.kiss.last_delta, None
        kiss_to_odom = self.origin @ base_T_sensor
        odom_T_sensor = kiss_to_odom @ sensor_pose
        if self.ground is not None:
            odom_T_sensor = self._hold_to_ground(odom_T_sensor, deskewed.compress(~keep, axis=0)[::GROUND_STRIDE])
            sensor_pose = np.linalg.inv(kiss_to_odom) @ odom_T_sensor
        self._accept(sensor_pose, downsampled)
        odom_T_base = odom_T_sensor @ np.linalg.inv(base_T_sensor)
        if len(source) and weakest_horizontal(source @ odom_T_sensor[:3, :3].T) < self.config.health.degenerate_ratio:
            flags.append("degenerate")
        if self.last is not None:
            moved = np.linalg.norm(odom_T_base[:3, 3] - self.last.odom_T_base[:3, 3])
            if moved > self.config.health.max_speed * (end - self.last.stamp) + JUMP_MARGIN_M:
                flags.append("jump")
        points = (deskewed @ odom_T_sensor[:3, :3].T + odom_T_sensor[:3, 3]).astype(np.float32)
        self.last = Estimate(end, odom_T_base, odom_T_sensor, points, flags)
        return self.last

    def _align(self, source: np.ndarray, wheel: bool) -> np.ndarray:
        """kiss_icp's ICP of the registration points to its map from the motion prior (the steps of
        ``KissICP.register_frame`` up to its map update, which waits for the ground's height)."""
        k = self.kiss
        sigma = k.adaptive_threshold.get_threshold()
        guess = k.last_pose @ k.last_delta
        pose = self.icp[wheel].align_points_to_map(points=source, voxel_map=k.local_map, initial_guess=guess,
                                                   max_correspondance_distance=3 * sigma, kernel=sigma)
        k.adaptive_threshold.update_model_deviation(np.linalg.inv(guess) @ pose)
        return pose

    def _hold_to_ground(self, odom_T_sensor: np.ndarray, ground: np.ndarray) -> np.ndarray:
        """The estimate moved up or down and tilted onto the planes of the ground seen before (the ground
        fixes height, roll and pitch, the structure the rest); this sweep's near ground points (sensor
        frame) added to them."""
        ground = ground[np.einsum("ij,ij->i", ground[:, :2], ground[:, :2]) < GROUND_RANGE_M**2]
        ground = ground @ odom_T_sensor[:3, :3].T + odom_T_sensor[:3, 3]
        centre = odom_T_sensor[:3, 3]
        fit = self.ground.offset(ground, centre)
        if fit is not None:
            height, slope_x, slope_y = fit
            correction = np.eye(4)  # a tilt about the sensor that levels the sweep's ground, then the height
            correction[:3, :3] = Rotation.from_rotvec([-slope_y, slope_x, 0.0]).as_matrix()
            correction[:3, 3] = centre - correction[:3, :3] @ centre - [0.0, 0.0, height]
            odom_T_sensor = correction @ odom_T_sensor
            ground = ground @ correction[:3, :3].T + correction[:3, 3]
        self.ground.add(ground)
        return odom_T_sensor

    def _accept(self, sensor_pose: np.ndarray, downsampled: np.ndarray | None) -> None:
        """kiss_icp's map takes the sweep at its final pose, and the motion model the motion."""
        if downsampled is not None:
            self.kiss.local_map.update(downsampled, sensor_pose)
        self.kiss.last_delta = np.linalg.inv(self.kiss.last_pose) @ sensor_pose
        self.kiss.last_pose = sensor_pose
