"""A service that cannot start says why in one line (the file, line and column, or the key), and one
that cannot reach its router says so once and keeps trying."""

import logging
import subprocess

import pytest
import yaml

from services.odometry.config import OdometryConfig
from sge.runtime import RouterLink
from sge.settings import ConfigError

from .conftest import PY, REPO, free_port, loopback_config


def start(module: str, *args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", module, *args], capture_output=True, text=True, timeout=timeout, cwd=REPO)


def test_malformed_yaml_is_one_line_with_file_line_and_column(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: r\nzenoh:\n  mode: peer\n  connect: [tcp/127.0.0.1:7447\n")
    with pytest.raises(ConfigError, match=rf"^{bad}:5:1: expected ',' or '\]', but got '<stream end>'$"):
        OdometryConfig.load(bad)
    out = start("services.sampler", "--config", str(bad))
    assert out.returncode == 2
    assert out.stderr.splitlines() == [f"sge-sampler: invalid configuration: {bad}:5:1: expected ',' or ']', but got '<stream end>'"]


def test_an_invalid_value_names_the_file_and_each_failing_key(tmp_path):
    path = tmp_path / "odometry.yaml"
    path.write_text(yaml.safe_dump({"zenoh": {"mode": "bogus"}, "not_a_setting": 3}))
    out = start("services.odometry", "--config", str(path))
    assert out.returncode == 2
    assert out.stderr.splitlines() == [
        f"sge-odometry: invalid configuration: {path}: zenoh.mode: Input should be 'peer', 'client' or 'router' "
        "(got 'bogus'); not_a_setting: Extra inputs are not permitted (got 3)"]
    with pytest.raises(ConfigError, match=f"^{tmp_path / 'none.yaml'}: cannot read it"):
        OdometryConfig.load(tmp_path / "none.yaml")


def test_a_client_whose_router_is_not_there_says_so_in_one_line(tmp_path):
    config = loopback_config(tmp_path / "odometry.yaml", free_port())
    config.write_text(config.read_text().replace("mode: peer", "mode: client"))
    out = start("services.odometry", "--config", str(config))
    assert out.returncode == 2
    assert len(out.stderr.splitlines()) == 1 and "sge-odometry: cannot start: Zenoh: Unable to connect" in out.stderr


class Link:
    def __init__(self, *states: bool):
        self.states = list(states)

    def linked(self) -> bool:
        return self.states.pop(0)


def test_the_router_link_is_reported_once_down_and_once_back(caplog):
    caplog.set_level(logging.INFO, logger="sge.runtime")
    link = RouterLink(Link(True, False, False, False, True, True), "odometry", ["tcp/127.0.0.1:7447"])
    for _ in range(6):
        link.check()
    said = [(r.levelname, r.getMessage()) for r in caplog.records]
    assert said == [
        ("WARNING", "odometry cannot reach tcp/127.0.0.1:7447 (is the router up?); Zenoh keeps trying"),
        ("INFO", "odometry reached tcp/127.0.0.1:7447"),
    ]


@pytest.mark.integration
def test_a_peer_started_before_its_router_warns_once_and_keeps_running(tmp_path):
    config = loopback_config(tmp_path / "odometry.yaml", free_port())  # nothing listens there
    out = start("services.odometry", "--config", str(config), "--max-seconds", "5")
    assert out.returncode == 0, out.stderr
    assert out.stderr.count("cannot reach") == 1 and "Zenoh keeps trying" in out.stderr
    assert "odometry stopped after" in out.stderr
