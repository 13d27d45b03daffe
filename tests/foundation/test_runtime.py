"""The service runtime, through a real entry point: config precedence, bounded modes, SIGTERM, liveliness."""

import os
import signal
import subprocess
import time

import pytest
import yaml

from services.odometry.config import OdometryConfig

from .conftest import PY, free_port, healthy, loopback_config, wait_until

ODOMETRY = [PY, "-m", "services.odometry"]


def dump(*args, env=None) -> dict:
    out = subprocess.run([*ODOMETRY, *args, "--dump-config"], capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    return yaml.safe_load(out.stdout)


def test_dump_config_prints_the_typed_defaults():
    config = dump()
    assert config == OdometryConfig().model_dump(mode="json")
    assert config["zenoh"]["multicast_scouting"] is False


def test_environment_beats_yaml_beats_defaults(tmp_path, monkeypatch):
    path = tmp_path / "odometry.yaml"
    path.write_text(yaml.safe_dump({"robot": "from_file", "max_pose_age_s": 0.5, "zenoh": {"mode": "client"}}))
    monkeypatch.setenv("SGE_ODOMETRY_ROBOT", "from_env")
    monkeypatch.setenv("SGE_ODOMETRY_ZENOH__CONNECT", '["tcp/10.1.2.3:7447"]')
    config = dump("--config", str(path), env=dict(os.environ))
    assert config["robot"] == "from_env"
    assert config["max_pose_age_s"] == 0.5
    assert config["zenoh"]["mode"] == "client"
    assert config["zenoh"]["connect"] == ["tcp/10.1.2.3:7447"]
    assert config["pose_buffer"] == OdometryConfig().pose_buffer


def test_invalid_configuration_exits_2_with_a_message(tmp_path):
    path = tmp_path / "odometry.yaml"
    path.write_text("not_a_setting: 3\n")
    out = subprocess.run([*ODOMETRY, "--config", str(path)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert "invalid configuration" in out.stderr and "not_a_setting" in out.stderr


@pytest.mark.integration
def test_max_seconds_exits_0(tmp_path):
    config = loopback_config(tmp_path / "odometry.yaml", free_port())
    started = time.monotonic()
    out = subprocess.run([*ODOMETRY, "--config", str(config), "--max-seconds", "1"], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "odometry stopped after" in out.stderr
    assert time.monotonic() - started < 30


@pytest.mark.integration
def test_liveliness_while_alive_and_clean_exit_on_sigterm(tmp_path, spawn, router):
    config = loopback_config(tmp_path / "odometry.yaml", router)
    proc = spawn([*ODOMETRY, "--config", str(config), "--log-format", "json"], stderr=subprocess.PIPE, text=True)
    assert wait_until(lambda: healthy("odometry", config), 30), "no liveliness token from odometry"
    assert not healthy("segmentation", config)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=15) == 0
    logs = [yaml.safe_load(line) for line in proc.stderr.read().splitlines() if line.startswith("{")]
    assert any("SIGTERM received" in entry["msg"] for entry in logs)
    assert not healthy("odometry", config)
