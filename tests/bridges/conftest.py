import json
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import pytest

from app.mission.config import MissionConfig
from app.mission.memory import run_in_memory
from services.recorder.config import RecorderConfig
from services.recorder.node import RecorderNode

CLIENTS = Path(__file__).resolve().parents[1] / "clients"
RECORDED = MissionConfig(world="box", seed=0, budget_s=30.0, results_dir=Path("results"), profile="fast")


@pytest.fixture(scope="session")
def node_clients() -> Path:
    """tests/clients with its npm packages installed (from the registry, once)."""
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("node and npm are needed for the independent MCAP and Foxglove clients")
    if not (CLIENTS / "node_modules" / "@mcap" / "core").is_dir():
        subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=CLIENTS, check=True, capture_output=True,
                       timeout=300)
    return CLIENTS


def read_with_mcap_core(clients: Path, path: Path) -> dict:
    """The file as @mcap/core reads it: profile, complete (footer seen), channels and their counts."""
    run = subprocess.run(["node", str(clients / "mcap_summary.mjs"), str(path)], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    return json.loads(run.stdout)


@pytest.fixture(scope="session")
def recorded(tmp_path_factory) -> tuple[Path, Counter]:
    """A 30 s box mission in memory, recorded; and what was published, key by key (a raw tap)."""
    out = tmp_path_factory.mktemp("rec") / "mission.mcap"
    published: Counter = Counter()

    def recorder(bus):
        bus.subscribe_raw("sge/robot/**", lambda key, *_: published.update([key]))
        return RecorderNode(bus, RecorderConfig(output=out, view_rate_hz=0.0))

    mission = RECORDED.model_copy(update={"results_dir": out.parent / "results"})
    run_in_memory(mission, observers=[recorder])
    return out, published
