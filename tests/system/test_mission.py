"""The whole distributed stack (every service its own process over Zenoh) against the in-memory run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.mission.config import MissionConfig
from app.mission.memory import run_in_memory
from app.mission.report import simulator_explored, summary

WORLD, SEED, BUDGET = "box", 0, 480.0  # completes in about 375 s (it looks around from places 3 m apart)
COVERAGE_TOLERANCE = 10.0  # percentage points: free-running, Zenoh runs are not bit-identical (wall-clock timing)


@pytest.mark.system
def test_free_running_distributed_mission_completes_like_the_in_memory_run(tmp_path: Path) -> None:
    results = tmp_path / "zenoh"
    run = subprocess.run(
        [sys.executable, "-m", "app.cli", "run", "--world", WORLD, "--seed", str(SEED), "--budget", str(BUDGET),
         "--rtf", "4", "--lockstep", "off", "--results", str(results)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    zenoh = json.loads((results / "metrics.json").read_text())
    for name in ("metrics.json", "trajectory.csv", "explored_volume.png", "map.png"):
        assert (results / name).stat().st_size > 0, name
    assert zenoh["transport"] == "zenoh"
    assert zenoh["complete"], zenoh["end"]
    columns, _, voxel = simulator_explored(results / "sim")  # what map.png draws as explored
    centres = (columns + 0.5) * voxel
    assert (np.abs(centres) < 10).all(axis=1).sum() >= 0.95 * (20 / voxel) ** 2  # the whole box floor
    assert (np.abs(centres) < 11).all()  # and nothing beyond its walls

    mission = MissionConfig(world=WORLD, seed=SEED, budget_s=BUDGET, results_dir=tmp_path / "memory")
    memory = summary(mission, run_in_memory(mission))
    assert memory["complete"]
    assert abs(zenoh["coverage"] - memory["coverage"]) <= COVERAGE_TOLERANCE, (zenoh["coverage"], memory["coverage"])
    assert zenoh["latency"]["frames_measured"] > 0


@pytest.mark.system
def test_exactly_lockstepped_mission_over_zenoh_is_the_in_memory_mission(tmp_path: Path) -> None:
    """Every message handed out in the in-memory bus's order: the same robot path, step for step."""
    world, budget = "campus", 40.0
    results = tmp_path / "zenoh"
    run = subprocess.run(
        [sys.executable, "-m", "app.cli", "run", "--world", world, "--budget", str(budget), "--profile", "fast",
         "--lockstep", "exact", "--rtf", "20", "--results", str(results)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert run.returncode == 0, run.stderr[-3000:]
    mission = MissionConfig(world=world, budget_s=budget, profile="fast", results_dir=tmp_path / "memory")
    run_in_memory(mission)
    zenoh_path = (results / "sim" / "trajectory.csv").read_text().splitlines()
    memory_path = (tmp_path / "memory" / "sim" / "trajectory.csv").read_text().splitlines()
    steps = min(len(zenoh_path), len(memory_path))
    assert steps >= budget / 0.1 and zenoh_path[:steps] == memory_path[:steps]
    assert float(memory_path[steps - 1].split(",")[5]) >= 0 and len({line.split(",")[1] for line in memory_path}) > 10  # it moved
