from pathlib import Path

from pydantic import Field

from services.planner.core import PlannerParams
from sge.settings import ServiceSettings, service_config


class PlannerConfig(PlannerParams, ServiceSettings):
    """Solver and goal-list parameters (PlannerParams, SolverSettings) plus the service's own."""

    model_config = service_config("planner")

    # The robot must move this far (m) since the last solve before odometry alone triggers a
    # re-solve; new batches and removals always re-solve.
    resolve_distance: float = Field(2.0, gt=0)
    state_dir: Path | None = Path("results/state")  # None: keep no state across restarts
    state_file: str = "planner.npz"

    def state_path(self) -> Path | None:
        return None if self.state_dir is None else self.state_dir / self.state_file
