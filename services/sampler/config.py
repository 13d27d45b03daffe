from pathlib import Path
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from sge.settings import ServiceSettings, service_config

RoleName = Literal["traversable", "baseline", "obstacle", "interest", "ignore"]
DistanceMetric = Literal["opencv_l2", "quasi_euclidean"]  # the step costs: services/sampler/utility.py STEPS


class ClassRole(BaseModel):
    """What one class means to the utility. Fields that do not apply to the role are ignored.

    ``role: interest`` is an object of interest that is not itself driveable (a sign); ``interest: true``
    makes a traversable, baseline or obstacle class an object of interest as well ("favour the trail").
    """

    model_config = ConfigDict(extra="forbid")

    role: RoleName
    c_a: float | None = Field(default=None, allow_inf_nan=False)  # traversable (None: the global c_a)
    c_b: float | None = Field(default=None, allow_inf_nan=False)  # obstacle (None: the global c_b)
    value: float | None = Field(default=None, ge=0, allow_inf_nan=False)  # baseline / interest pixels' own U
    interest: bool = False

    @model_validator(mode="before")
    @classmethod
    def _from_role_name(cls, v: Any) -> Any:
        return {"role": v} if isinstance(v, str) else v

    @property
    def is_interest(self) -> bool:
        return self.role == "interest" or (self.interest and self.role != "ignore")


def simulator_roles() -> dict[str, ClassRole]:
    """Roles of the simulator's classes (schemas/classes.py)."""
    table = {
        "traversable": ("ground", "trail", "tunnel_floor"),
        "baseline": ("grass", "vegetation"),
        "obstacle": ("mud", "rock", "wall", "door", "tree_trunk", "ceiling"),
        "interest": ("sign",),
        "ignore": ("none",),
    }
    return {name: ClassRole(role=role) for role, names in table.items() for name in names}


class SamplerConfig(ServiceSettings):
    model_config = service_config("sampler")

    # Eq. (1) coefficients, paper defaults; per-class c_a / c_b in ``roles`` override c_a / c_b.
    c_a: float = Field(default=3.0, allow_inf_nan=False)
    c_b: float = Field(default=5.0, allow_inf_nan=False)
    c_b_scale: float = Field(default=1.0, ge=0, allow_inf_nan=False)  # times every c_b_j (0: the "no c_b" ablation)
    c_c: float = Field(default=0.2, ge=0, allow_inf_nan=False)  # 1/pixel
    c_d: float = Field(default=8.0, allow_inf_nan=False)  # 1/m
    m: int = Field(default=8, ge=1, le=1000)  # pixels sampled per frame
    baseline_value: float = Field(default=0.5, ge=0, allow_inf_nan=False)
    # D of eq. (1), a 3x3 chamfer distance. opencv_l2 (the default): OpenCV's DIST_L2 mask 3, steps 0.955
    # and 1.3693, closer to the Euclidean distance (errors of both in the README). quasi_euclidean: steps
    # 1 and sqrt(2), MATLAB's bwdist 'quasi-euclidean'.
    distance_metric: DistanceMetric = "opencv_l2"
    roles: dict[str, ClassRole] = Field(default_factory=simulator_roles)  # merged over simulator_roles()
    unknown_class_role: ClassRole = ClassRole(role="ignore")  # names with no entry in ``roles``

    # Flat hazards the navigation stack's geometry cannot see. A pixel whose straight approach strip (the
    # vehicle's width, laid on the ground) shows one is not proposed, and their pixels go to the navigation
    # stack as world points to keep out of (HAZARDS). Empty: neither.
    hazards: list[str] = Field(default_factory=lambda: ["mud"])
    approach_half_width: float = Field(default=0.45, ge=0)  # m: the vehicle's half width and a margin
    hazard_stride: int = Field(default=2, ge=1)  # every n-th row and column of hazard pixels is projected
    hazard_cell: float = Field(default=0.25, gt=0)  # m: one published point per square this wide

    # A traversable or object-of-interest pixel labelled with less confidence than this draws no goal and
    # attracts none: a network's doubtful pixels sit at class edges and far off, where U is highest. Labels
    # without a confidence (the oracle's) are taken as certain. 0: every pixel counts.
    min_confidence: float = Field(default=0.9, ge=0, le=1)
    mode: Literal["utility", "uniform"] = "utility"  # uniform: every traversable pixel with valid depth
    replace: bool = False  # False: m distinct pixels (sequential sampling without replacement)
    seed: int = 0
    state_dir: Path | None = None  # where the RNG's state is kept (sge run gives one): None, not kept
    min_depth: float | None = Field(default=None, ge=0)  # m; None: the camera's depth_min
    max_depth: float | None = Field(default=None, gt=0)  # m; None: the camera's depth_max

    debug: bool = False  # publish the Fig. 3 panels on SAMPLER_DEBUG
    pair_tolerance_s: float = Field(default=1e-3, ge=0)  # labels and depth belong to one frame
    pair_queue: int = Field(default=16, ge=1)  # unpaired images kept of each: covers labels ~0.5 s late at 30 Hz
    # Labels this much older than the newest depth image are a stale view (a slow or cut-off segmentation):
    # dropped, never sampled.
    max_label_age_ms: float = Field(default=300.0, gt=0)
    max_pose_age_s: float = Field(default=0.1, ge=0)  # pose lookup tolerance around the frame stamp
    pose_buffer: int = Field(default=200, ge=1)
    max_pending_frames: int = Field(default=2, ge=0)  # sampled frames waiting for their pose
    # A draw on ground the supervisor has explored is refused downstream (validator, planner). With this
    # above 1 the sampler draws m times as many pixels and keeps the first m whose points are outside the
    # explored region (supervisor/explored), so each frame still offers m goals where there is new
    # ground to offer. 1: m draws, none refused here.
    explored_draws: int = Field(default=8, ge=1, le=64)
    explored_z_tolerance: float = Field(default=0.3, ge=0)  # m, as the validator's: ground straddles voxel layers

    @field_validator("roles", mode="before")
    @classmethod
    def _over_the_simulator_table(cls, v: Any) -> Any:
        """A partial table changes or adds classes; the simulator's others keep their roles."""
        return {**simulator_roles(), **v} if isinstance(v, dict) else v
