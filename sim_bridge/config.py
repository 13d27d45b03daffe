from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from sge.settings import ServiceSettings, service_config


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid")


class LidarSettings(_Section):
    beams: int = Field(16, gt=0)
    fov_deg: float = 30.0  # vertical, centred on the horizon: ±15°
    # 900 columns (0.4°) instead of a real VLP-16's 1800 at 10 Hz: a quarter of the rays, same vertical
    # pattern, still ~7 cm between columns at 10 m.
    columns: int = Field(900, gt=0)
    min_range: float = 0.1  # m
    max_range: float = 130.0  # m
    noise_sigma: float = 0.008  # m, along the ray
    height: float = 0.75  # m above base_link (on the ground)
    rate_hz: float = Field(5.0, gt=0)
    offset_s: float = 0.0  # first sweep's stamp
    # True: each column cast from the vehicle's pose at its firing time, as a spinning LiDAR on a moving
    # robot measures, per-point times kept (KISS-ICP missions: app.mission.variants.KISS_SENSORS).
    # False: the whole sweep from the pose at its stamp, no per-point times (ground-truth odometry needs
    # no deskewing, and the measured benchmark missions stay what they were)
    motion_distortion: bool = False


class WheelOdometrySettings(_Section):
    """The base's own odometry: integrated wheel speeds with a real base's errors."""

    enabled: bool = True
    scale_error: float = 0.02  # distance reads this much long, the whole mission (tyre radius)
    slip_sigma: float = Field(0.03, ge=0)  # relative noise on each step's distance
    yaw_scale_error: float = 0.03  # turns read this much large (track width)
    yaw_sigma_deg: float = Field(0.2, ge=0)  # noise on each step's turn


class CameraSettings(_Section):
    width: int = Field(320, gt=0)
    height: int = Field(240, gt=0)
    hfov_deg: float = Field(90.0, gt=0, lt=180)
    depth_min: float = 0.2  # m
    depth_max: float = 20.0  # m
    render_range: float = 120.0  # m; colour and labels beyond depth_max, sky beyond this
    mount_xyz: tuple[float, float, float] = (0.3, 0.0, 0.6)  # base_link -> optical frame origin
    pitch_deg: float = 10.0  # downwards, so the ground ahead is in view
    depth_noise_rel: float = 0.005  # sigma = rel * depth
    dropout: float = 0.005  # share of valid depth pixels returned as 0
    rgb_noise: float = 2.0  # sigma in 8-bit levels
    sparse: bool = True  # cast every 2nd pixel, fill planar runs exactly (sim_bridge.render); False casts all
    rate_hz: float = Field(5.0, gt=0)
    offset_s: float = 0.1  # frames between sweeps, so the two streams have their own stamps


class VehicleSettings(_Section):
    max_speed: float = 2.0  # m/s, forward only
    max_yaw_rate_deg: float = 90.0  # deg/s
    max_accel: float = 2.5  # m/s^2
    radius: float = 0.3  # m, footprint for collision probes
    max_step: float = 0.2  # m, highest step it climbs
    max_slope_deg: float = 25.0
    probe_heights: tuple[float, ...] = (0.25, 0.55, 0.85)  # m above the ground
    mud_mode: Literal["crawl", "stuck"] = "stuck"
    mud_speed_factor: float = 0.1  # crawl: speed cap = factor * max_speed
    stuck_duration_s: float = 30.0  # stuck: immobile this long on entering mud


class NavSettings(_Section):
    window_m: float = 40.0  # rolling height grid around the robot
    cell_m: float = 0.125  # 0.25 m cells close 0.9 m doorways to a 0.6 m robot (lethal within its radius)
    obstacle_height: float = 0.15  # m above the local ground
    ground_window: int = 3  # cells: local ground = lowest point in this neighbourhood
    overhang_clearance: float = 1.2  # m above base_link: higher returns (ceilings, canopies) are ignored
    escape_slope_deg: float = Field(25.0, ge=0, lt=90)  # a boxed-in robot drives over cells this slope explains
    inflation_m: float = 0.6  # high cost this close to an obstacle; lethal within the vehicle radius
    goal_tolerance: float = 0.75  # m, in xy
    level_tolerance: float = 1.0  # m; at the goal's xy but further than this in z: another level
    progress_timeout_s: float = 20.0  # sim time without getting 0.5 m closer
    replan_period_s: float = 1.0
    lookahead_m: float = 1.2


class LockstepSettings(_Section):
    """Keep step with the services (CARLA's synchronous mode, Gazebo's lockstep): the clock starts when
    all of them are alive, and after every step waits until each has handled what the step caused."""

    services: list[str] = Field(default_factory=list)  # empty: free-running, as on a real robot
    # alive before the clock starts (so they miss nothing), never stepped with: a recorder, a live view
    observers: list[str] = Field(default_factory=list)
    # exact: the simulator hands every message to every service in the in-memory bus's order (the
    # same mission as in memory; services and simulator need ``sequenced: true``). settle: services
    # handle messages as they come, and each step waits until all has been taken in (fewer queries a
    # step, but the order across publishers varies, and with it the mission).
    order: Literal["exact", "settle"] = "exact"
    # exact: sensor topic path -> the services that publish it (the mission's access table); a service's
    # sample on one goes in a dispatch ahead of its place only past entries of other services
    publishers: dict[str, list[str]] = Field(default_factory=dict)
    # wall clock for a sync query (every settle round; the exact order's start); a service that does
    # not answer is counted and skipped
    reply_timeout_s: float = Field(2.0, gt=0)
    # exact: wall clock a service may take over what it is handed (its first frame may compile for
    # seconds); one that takes longer is counted and its messages are lost
    call_timeout_s: float = Field(60.0, gt=0)
    # wall clock the clock waits for a lock-stepped service that vanished (killed, restarting) to be back,
    # so that a restart costs wall time, not mission time; then it steps on without it (counted)
    restart_wait_s: float = Field(30.0, ge=0)
    max_rounds: int = Field(50, ge=2)  # queries per step before it goes on unsettled (counted)
    quiet_s: float = Field(0.2, gt=0)  # wall clock the answers stay alike before the baseline is taken


class SimConfig(ServiceSettings):
    model_config = service_config("sim_bridge")

    world: str = "box"  # generator name (sim_bridge.worlds) or a mesh file path
    seed: int = 0
    real_time_factor: float = Field(1.0, gt=0)
    physics_dt: float = Field(0.1, gt=0, le=0.2)  # s; POSE_GT at 10 Hz, sensors on multiples of it
    metrics_rate_hz: float = 1.0
    nav_status_rate_hz: float = 1.0
    max_sim_time: float = 0.0  # s; 0 = until stopped
    results_dir: str = "results/sim"
    results_period_s: float = 30.0  # sim time between metrics.json / trajectory.csv rewrites
    # where each step's end is saved (sge run gives one), so a restarted simulator goes on from there: None, not kept
    state_dir: Path | None = None
    explorable_volume: bool = True  # compute (or load from cache) the ground truth for coverage
    # places the ground truth looks from: every reachable cell of this grid (multiples of 0.5 m), so that
    # no run, looking from wherever it drives, passes it by more than rounding
    explorable_spacing_m: float = Field(0.5, ge=0.5)
    cache_dir: str = "results/cache"
    camera_enabled: bool = True
    # goals and hazards come in the robot's odometry frame: the navigation stack reads odometry and
    # drives to where the estimate puts them (False: world frame, which ground-truth odometry is)
    odometry_frame: bool = False
    lidar: LidarSettings = LidarSettings()
    wheel_odometry: WheelOdometrySettings = WheelOdometrySettings()
    camera: CameraSettings = CameraSettings()
    vehicle: VehicleSettings = VehicleSettings()
    nav: NavSettings = NavSettings()
    lockstep: LockstepSettings = LockstepSettings()

    @model_validator(mode="after")
    def _sequenced_when_exact(self) -> "SimConfig":
        if self.lockstep.services and self.lockstep.order == "exact" and not self.sequenced:
            raise ValueError("lockstep.order exact hands out every message itself: it needs sequenced: true here "
                             "and in every service it names (or lockstep.order: settle)")
        return self
