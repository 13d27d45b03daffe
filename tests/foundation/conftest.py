"""Fixtures for tests that run real processes on 127.0.0.1: free ports, configs, and no process left behind."""

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from app.launch_config import REPO

PY = sys.executable


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def loopback_config(path: Path, router_port: int, **extra) -> Path:
    """A service config that joins a router on 127.0.0.1:<router_port>, as deploy/config/*.yaml do on 7447."""
    zenoh = {"mode": "peer", "listen": ["tcp/127.0.0.1:0"], "connect": [f"tcp/127.0.0.1:{router_port}"]}
    path.write_text(yaml.safe_dump({"robot": "robot", "zenoh": zenoh, "diagnostics_period_s": 0.5, **extra}))
    return path


def process_alive(pid: int) -> bool:
    """True while the pid exists and is not a zombie (read from /proc, no psutil)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def group_members(pgid: int) -> list[int]:
    """Live processes whose process group is ``pgid``."""
    members = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except (FileNotFoundError, ProcessLookupError):
                continue
            if int(fields[2]) == pgid and fields[0] != "Z":
                members.append(int(entry.name))
    return members


def wait_until(condition, timeout: float, interval: float = 0.1) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(interval)
    return condition()


def healthy(service: str, config: Path | None = None, connect: str | None = None) -> bool:
    argv = [PY, "-m", "sge.health", service]
    argv += ["--config", str(config)] if config else []
    argv += ["--connect", connect] if connect else []
    return subprocess.run(argv, capture_output=True, timeout=30).returncode == 0


@pytest.fixture
def spawn():
    """Start processes in their own process group; whatever is left is killed at teardown."""
    started: list[subprocess.Popen] = []

    def start(argv, **kwargs) -> subprocess.Popen:
        env = {**os.environ, "PYTHONUNBUFFERED": "1", **kwargs.pop("env", {})}
        proc = subprocess.Popen(argv, env=env, start_new_session=True, **kwargs)
        started.append(proc)
        return proc

    yield start
    for proc in started:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture
def router(spawn):
    """A Zenoh router (``python -m sge.router``) on a free loopback port; yields the port."""
    port = free_port()
    proc = spawn(
        [PY, "-m", "sge.router", "--config", str(REPO / "deploy/zenoh/router.json5"), "--listen", f"tcp/127.0.0.1:{port}"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    assert wait_until(lambda: healthy("router", connect=f"tcp/127.0.0.1:{port}"), 20), "router did not start"
    yield port
    proc.terminate()
    assert proc.wait(timeout=10) == 0
