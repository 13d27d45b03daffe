from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, Field

Planner = Literal["sge", "sge_uniform", "frontier"]
Profile = Literal["full", "fast"]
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
    lockstep: bool = False  # Zenoh runs only: the simulator keeps step with the services (else free-running)
    results_dir: Path = Path("results/mission")
    robot: str = "robot"
    overrides: dict[str, dict] = Field(default_factory=dict)  # service -> config values

    @property
    def label(self) -> str:
        return "+".join([self.planner, *self.ablations])
