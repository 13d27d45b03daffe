"""The explorable volume bounds a run that looks from more places than usual (coverage <= 100.5 %)."""

from pathlib import Path

import pytest

from app.mission.config import MissionConfig
from app.mission.memory import run_in_memory
from app.mission.report import summary

MESH = Path(__file__).resolve().parents[1] / "data" / "meshes" / "obstacle_world.stl"


@pytest.mark.system
def test_a_mission_that_looks_around_everywhere_stays_within_the_explorable_volume(tmp_path):
    eager = {"look_around_turns": 7, "look_around_after_s": 0.5, "revisit_spacing": 1.0}  # looks from many places
    mission = MissionConfig(world=str(MESH), budget_s=240, results_dir=tmp_path,
                            overrides={"supervisor": eager, "sim_bridge": {"cache_dir": str(tmp_path / "cache")}})
    result = summary(mission, run_in_memory(mission))
    assert result["explored_volume"] > 0.9 * result["explorable_volume"]  # it did explore the site
    assert result["coverage"] <= 100.5, result["coverage"]
