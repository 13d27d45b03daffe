from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field

Planner = Literal["sge", "sge_uniform", "frontier", "nbv"]
Profile = Literal["full", "fast", "vlp16"]
Ablation = Literal["no_taboo", "no_relocation", "no_ca", "no_cb", "no_cd", "trail_interest"]


class MissionConfig(BaseModel):
    """One mission: a world (generator + seed, or a mesh file), a planner variant, a budget."""

    world: str = "campus"  # a generator name or a mesh file path
    seed: int = 0
    planner: Planner = "sge"
    ablations: list[Ablation] = Field(default_factory=list)
    budget_s: float = 1800.0  # sim time
    profile: Profile = "full"  # "fast": lighter sensors for benchmark sweeps (see variants.PROFILES)
    real_time_factor: float = 4.0  # Zenoh runs only, a cap when lock-stepped; the in-memory bus runs as fast as it can
    # Zenoh runs only: the simulator keeps step with the services, "exact" in the in-memory bus's order
    # (the same mission), "settle" as messages come (sim_bridge.config.LockstepSettings); "off": it runs
    # on its own timer, as a real robot's sensors do
    lockstep: Literal["exact", "settle", "off"] = "exact"
    # model: the trained network segments the camera's RGB; oracle: the simulator's own labels
    segmentation: Literal["oracle", "model"] = "oracle"
    # kiss_icp: every service works from LiDAR odometry (the odometry frame is the robot's start pose);
    # ground_truth: from the simulator's pose
    odometry: Literal["ground_truth", "kiss_icp"] = "ground_truth"
    results_dir: Path = Path("results/mission")
    robot: str = "robot"
    overrides: dict[str, dict] = Field(default_factory=dict)  # service -> config values

    @property
    def stepped(self) -> bool:
        return self.lockstep != "off"

    @property
    def sim_results_dir(self) -> Path:
        """Where the simulator writes its own metrics, trajectory and explored voxels."""
        return self.results_dir / "sim"

    @property
    def label(self) -> str:
        return "+".join([self.planner, *self.ablations])
