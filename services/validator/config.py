from typing import Literal, Self

from pydantic import BaseModel, Field, model_validator

from sge.settings import ServiceSettings, service_config


class BoundarySettings(BaseModel):
    """The exploration region; neither set = unbounded, both set = a point must be inside both."""

    box: tuple[float, float, float, float, float, float] | None = None  # xmin, ymin, zmin, xmax, ymax, zmax (m)
    polygon: list[tuple[float, float]] | None = None  # xy vertices (m), any orientation

    @model_validator(mode="after")
    def _check(self) -> Self:
        if self.box is not None and any(lo >= hi for lo, hi in zip(self.box[:3], self.box[3:], strict=True)):
            raise ValueError(f"boundary box needs min < max on every axis, got {self.box}")
        if self.polygon is not None and len(self.polygon) < 3:
            raise ValueError(f"boundary polygon needs at least 3 vertices, got {len(self.polygon)}")
        return self


class TraversabilitySettings(BaseModel):
    """Local height grid from registered LiDAR scans, in a window that follows the robot."""

    enabled: bool = True
    cell_size: float = Field(0.25, gt=0)  # m
    window_size: float = Field(40.0, gt=0)  # m, side of the square window centred on the robot
    obstacle_height: float = Field(0.15, gt=0)  # m above the local ground
    max_slope_deg: float = Field(20.0, gt=0, lt=90)
    ground_radius: float = Field(1.5, gt=0)  # m, neighbourhood searched for the local ground
    # m, searched for ground under a candidate whose own cell is unobserved: LiDAR rings leave gaps of
    # several metres at 10-15 m, where a camera still sees tree canopies (with ground_radius alone, goals
    # up in the canopy failed "on another level")
    gap_ground_radius: float = Field(4.0, gt=0)
    slope_baseline: float = Field(0.75, gt=0)  # m, half the span of the central difference for slopes
    robot_radius: float = Field(0.4, ge=0)  # m, footprint that must be free of obstacles and steep cells
    ground_tolerance: float = Field(0.3, gt=0)  # m, |candidate z - cell ground| allowed
    overhead_clearance: float = 1.5  # m above the robot: higher points (canopy, ceiling) are ignored
    overhead_ratio: float = 0.1  # extra clearance per metre of horizontal distance (terrain rises ahead)
    # The VLP-16 leaves the ground between its rings unobserved (at 10 m range the gap is ~5 m) and
    # nothing is observed before the robot first moves, so rejecting unobserved cells would starve
    # the planner at start; the navigation stack's own height grid covers what appears later.
    unobserved: Literal["accept", "reject"] = "accept"


class ValidatorConfig(ServiceSettings):
    model_config = service_config("validator")

    boundary: BoundarySettings = BoundarySettings()
    traversability: TraversabilitySettings = TraversabilitySettings()
    taboo_radius: float = Field(1.0, ge=0)  # m, sphere around the candidate tested against taboo cubes
    # Ground points straddle voxel layers; a candidate also counts as explored when the voxel this far
    # above or below it is explored.
    explored_z_tolerance: float = Field(0.3, ge=0)  # m
    request_state_on_start: bool = True  # ask for the supervisor's taboo list and explored set (and the plan)
    # The camera sees farther than the LiDAR's grid reaches: a waypoint accepted out there (a tree's crown
    # labelled vegetation, 3 m up) is checked again against later scans, and revoked once they place it
    # above the ground (otherwise the robot drove under it and failed "on another level", a taboo region).
    # On by default since the sampler draws off explored ground, which puts more goals on crowns (BENCHMARKS.md).
    recheck_plan: bool = True
    recheck_period_s: float = Field(1.0, ge=0)  # s (message time) between checks of the plan
    # m between a planned waypoint and the ground seen there that revokes it: another level, as the
    # navigation stack judges (a point in a bush's cell, a few decimetres up, is still reached)
    recheck_tolerance_m: float = Field(1.0, gt=0)
