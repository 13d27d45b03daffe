"""sge run's configs and its view of the simulator's pace: the achieved real-time factor, when to give up."""

import argparse

import pytest
import yaml

from app.mission.cli import WallLimit, write_configs
from app.mission.config import MissionConfig
from app.mission.live import AchievedRate


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_achieved_rate_is_sim_seconds_per_wall_second_over_the_window():
    clock = Clock()
    rate = AchievedRate(window_s=10.0, clock=clock)
    assert rate.update(0.0) == 0.0
    for second in range(1, 31):
        clock.t = float(second)
        achieved = rate.update(4.0 * second if second <= 15 else 60.0 + 1.0 * (second - 15))
    assert achieved == 1.0  # the last ten wall seconds, not the whole run


def test_lockstepped_missions_end_only_when_sim_time_stops_moving():
    clock = Clock()
    wall = WallLimit(100.0, per_step=True, clock=clock)
    for second in range(0, 1000, 10):  # slow but moving: never given up
        clock.t = float(second)
        assert not wall.reached(second / 10)
    clock.t += 101.0
    assert wall.reached(99.0) and "no sim-time progress" in wall.reason  # the same sim time as 101 s ago


def test_free_running_missions_have_a_bound_on_the_whole_run():
    clock = Clock()
    wall = WallLimit(100.0, per_step=False, clock=clock)
    clock.t = 99.0
    assert not wall.reached(50.0)
    clock.t = 101.0
    assert wall.reached(60.0) and "wall-clock limit" in wall.reason


def test_a_lockstepped_mission_has_the_simulator_wait_for_every_other_service(tmp_path):
    def configs(**mission) -> dict[str, dict]:
        out = tmp_path / str(len(list(tmp_path.iterdir())))
        write_configs(MissionConfig(results_dir=tmp_path / "run", **mission), out, "tcp/127.0.0.1:7447")
        return {p.stem: yaml.safe_load(p.read_text()) for p in out.glob("*.yaml")}

    stepped = configs(lockstep="exact")
    assert stepped["sim_bridge"]["lockstep"]["services"] == [
        "odometry", "segmentation", "sampler", "validator", "planner", "supervisor"]
    assert stepped["planner"]["solution_limit"] == 1  # the in-memory benchmark's solve
    assert all(values["sequenced"] for values in stepped.values())  # the simulator hands out every message
    publishers = stepped["sim_bridge"]["lockstep"]["publishers"]  # so that it can hand some ahead
    assert publishers["odometry/odom"] == ["odometry"] and publishers["segmentation/labels"] == ["segmentation"]
    settled = configs(lockstep="settle")
    assert settled["sim_bridge"]["lockstep"]["order"] == "settle" and not any("sequenced" in v for v in settled.values())
    free = configs(lockstep="off")
    assert "lockstep" not in free["sim_bridge"] and "solution_limit" not in free["planner"]
    frontier = configs(lockstep="exact", planner="frontier")
    assert frontier["sim_bridge"]["lockstep"]["services"] == ["odometry", "frontier"]
    assert frontier["frontier"].get("strategy", "nearest") == "nearest"
    nbv = configs(lockstep="exact", planner="nbv")  # the same service, by its strategy
    assert nbv["sim_bridge"]["lockstep"]["services"] == ["odometry", "frontier"]
    assert nbv["frontier"]["strategy"] == "next_best_view" and nbv["sim_bridge"]["camera_enabled"] is False


def test_remote_services_are_not_started_here_and_a_router_config_adds_its_endpoints(tmp_path):
    from app.mission.cli import parse_args, topology

    router = tmp_path / "router.json5"
    router.write_text('{ mode: "router", listen: { endpoints: ["tls/10.9.8.7:7448"] } }')
    args = parse_args(["--remote", "segmentation", "--router-config", str(router), "--results", str(tmp_path / "r")])
    mission = MissionConfig(results_dir=tmp_path / "r", segmentation="model")
    (tmp_path / "r").mkdir()
    specs = topology(mission, args, tmp_path / "r", "tcp/127.0.0.1:7000")
    names = [s.name for s in specs]
    assert names[0] == "router" and "segmentation" not in names and "sampler" in names
    assert yaml.safe_load(specs[0].env["SGE_ROUTER_LISTEN"]) == ["tcp/127.0.0.1:7000", "tls/10.9.8.7:7448"]
    assert (tmp_path / "r" / "zenoh" / "router.json5").read_text() == router.read_text()
    frontier = parse_args(["--planner", "frontier", "--remote", "segmentation"])
    with pytest.raises(ValueError, match="not a service of this mission"):
        topology(MissionConfig(planner="frontier"), frontier, tmp_path / "r", "tcp/127.0.0.1:7000")


def test_recording_and_the_live_view_are_watchers_the_simulators_clock_waits_for(tmp_path):
    from app.mission.cli import RECORDING, parse_args, prepare

    args = parse_args(["--record", "--viz", "9100", "--budget", "10", "--results", str(tmp_path / "run")])
    _, specs = prepare(args, "tcp/127.0.0.1:7447")
    assert {"recorder", "viz"} <= {s.name for s in specs}
    written = {p.stem: yaml.safe_load(p.read_text()) for p in (tmp_path / "run" / "config").glob("*.yaml")}
    assert written["sim_bridge"]["lockstep"]["observers"] == ["recorder", "viz"]
    assert written["recorder"]["output"] == str(tmp_path / "run" / RECORDING)
    assert written["viz"]["live_port"] == 9100 and written["sampler"]["debug"] is True  # the utility panels


def test_sge_config_reads_dotted_keys_and_yaml_values():
    from app.config_cli import assignment, merged

    assert merged([assignment("boundary.box=[0, 0, 1]"), assignment("boundary.margin=0.5"), assignment("m=3")]) == \
        {"boundary": {"box": [0, 0, 1], "margin": 0.5}, "m": 3}
    for bad in ("m", "=3", "a..b=1", "m=[1,"):
        with pytest.raises(argparse.ArgumentTypeError):
            assignment(bad)
