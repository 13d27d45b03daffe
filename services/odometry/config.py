from typing import Literal

from pydantic import BaseModel, ConfigDict, Field

from sge.settings import ServiceSettings, service_config


class KissSettings(BaseModel):
    """Passed to kiss_icp's KISSConfig (voxel_size None: max_range / 100, as kiss_icp chooses)."""

    model_config = ConfigDict(extra="forbid")

    max_range: float = Field(100.0, gt=0)  # m
    min_range: float = Field(0.5, ge=0)  # m
    voxel_size: float | None = Field(0.5, gt=0)  # m (rooms and corridors need less than kiss_icp's max_range / 100)
    # kiss_icp's 20 points a voxel, 1e-4 step and 500 iterations take three to four times as long in
    # tunnels and forest for no better a match (BENCHMARKS.md, "Odometry")
    max_points_per_voxel: int = Field(3, gt=0)
    convergence_criterion: float = Field(1e-3, gt=0)  # ICP stops below this step
    max_iterations: int = Field(500, gt=0)  # ICP iterations a sweep at most (kiss_icp's 500)
    # with the base's odometry as the prior ICP starts near the answer, and more iterations only slide
    # it along a tunnel's or trail's axis (BENCHMARKS.md, "Odometry")
    prior_iterations: int = Field(5, gt=0)
    deskew: bool = True  # undo the motion during a sweep with each point's time
    max_threads: int = Field(1, ge=0)  # 0: every core


class HealthSettings(BaseModel):
    model_config = ConfigDict(extra="forbid")

    min_points: int = Field(100, ge=1)  # registration points (after voxelisation) below this: few_points
    degenerate_ratio: float = Field(0.05, gt=0, lt=1)  # weakest / strongest horizontal constraint below this
    max_speed: float = Field(4.0, gt=0)  # m/s; further between two scans than this allows (+ 0.5 m): jump


class OdometryConfig(ServiceSettings):
    model_config = service_config("odometry")

    # kiss_icp: LiDAR odometry (the robot's own estimate); ground_truth: the simulator's pose (benchmarks)
    source: Literal["ground_truth", "kiss_icp"] = "ground_truth"
    # the odometry frame is the robot's start pose in the site's frame (x, y, z, yaw in rad): where
    # the mission's boundary is drawn; ODOM_RESET restarts the estimate from another pose
    initial_pose: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    wheel_prior: bool = True  # the base's odometry as the motion prior (and deskew motion) when it arrives
    wheel_max_age_s: float = Field(0.25, gt=0)  # a wheel pose further than this from a sweep's end is not used
    # points lower than this above the ground under the sensor are left out of registration (kept in the
    # published scan): point-to-point ICP on a spinning LiDAR's ground rings pulls the estimate back
    # towards the last pose (BENCHMARKS.md, "Odometry"); None registers every point
    ground_clearance_m: float | None = Field(0.25, ge=0)
    # keep every n-th ground point as well (height, roll and pitch): less height drift in hilly
    # forest, more horizontal error on flat ground (BENCHMARKS.md, "Odometry"); None keeps none
    ground_stride: int | None = Field(None, ge=1)
    # height, roll and pitch held to least-squares planes of the ground seen before, a cell this size: with
    # the ground cut and trunks or walls vertical little else holds them (BENCHMARKS.md, "Odometry");
    # None: leave them to ICP
    ground_cell_m: float | None = Field(1.0, gt=0)
    max_sweep_s: float = Field(1.0, gt=0)  # a point time further than this from its sweep's stamp: a bad sweep
    kiss: KissSettings = KissSettings()
    health: HealthSettings = HealthSettings()
    max_pose_age_s: float = 0.25  # ground_truth: a sweep whose poses are further than this is dropped
    pose_buffer: int = 200
