"""A service killed and restarted from its state carries on the same mission: in memory (no message lost,
nothing but the restart differs) the robot drives exactly the path of the undisturbed mission."""

import pytest

from app.mission.config import MissionConfig
from bench.restart import mission_with_restart

MISSION = MissionConfig(world="box", seed=0, budget_s=40.0, lockstep="off", profile="fast")


@pytest.fixture(scope="module")
def undisturbed(tmp_path_factory):
    return mission_with_restart(MISSION, tmp_path_factory.mktemp("state"), None, 0.0)


@pytest.mark.parametrize("service", ["planner", "supervisor"])
def test_a_restart_from_saved_state_drives_the_same_path(service, undisturbed, tmp_path):
    restarted = mission_with_restart(MISSION, tmp_path / "state", service, 20.0)
    assert len(undisturbed.trajectory) > 50
    assert restarted.trajectory == undisturbed.trajectory
    assert restarted.metrics.coverage == undisturbed.metrics.coverage
