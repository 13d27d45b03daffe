"""A mission survives ``kill -9``: the launcher restarts the process, it resumes from its state, and a
lock-stepped mission then drives the path it would have driven undisturbed."""

import json
import os
import re
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest

from app.services import ROUTER, mission_services
from bench.faults import is_process, latest_pids, log_lines


def saved_waypoints(path) -> int:
    """Waypoints in the planner's state file (0 while there is none; it is renamed into place whole)."""
    try:
        with np.load(path) as saved:
            return len(saved["ids"])
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return 0


@pytest.mark.system
@pytest.mark.timeout(90)
def test_a_planner_killed_mid_mission_restarts_from_its_saved_state(tmp_path):
    results = tmp_path / "box"
    argv = [sys.executable, "-m", "app.cli", "run", "--world", "box", "--budget", "40", "--results", str(results)]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        state = results / "state" / "planner" / "planner.npz"
        deadline = time.monotonic() + 60
        while not saved_waypoints(state) and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.2)
        assert saved_waypoints(state), "the planner saved no waypoints"
        pid = latest_pids(log_lines(results))["planner"]
        assert is_process(pid, "planner", results)
        os.kill(pid, signal.SIGKILL)
        _, stderr = proc.communicate(timeout=max(deadline + 20 - time.monotonic(), 1))
    finally:
        if proc.poll() is None:
            proc.kill()
    lines = log_lines(results)
    assert proc.returncode == 0, stderr[-2000:]
    assert json.loads((results / "metrics.json").read_text())["end"].startswith(("time budget", "complete"))
    assert "[launch] planner crashed (killed by SIGKILL); restart 1/3 in 0.5 s" in lines
    restored = [m for m in map(re.compile(r"^\[planner\] .*restored (\d+) waypoints").match, lines) if m]
    assert restored and int(restored[-1][1]) > 0


def sampler_frames(results) -> int:
    """Frames the sampler has drawn for, by its state file (0 while there is none)."""
    try:
        return json.loads((results / "state" / "sampler" / "sampler.rng.json").read_text())["frames"]
    except (OSError, ValueError, KeyError):
        return 0


def box_mission(results, kills=()) -> list[str]:
    """``sge run`` on box for 40 s; each (service, ready) of ``kills``: SIGKILL the service once
    ``ready(results)``, in turn. The services' log."""
    argv = [sys.executable, "-m", "app.cli", "run", "--world", "box", "--budget", "40", "--results", str(results)]
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    pending, deadline = list(kills), time.monotonic() + 150
    try:
        while proc.poll() is None and time.monotonic() < deadline:
            if pending and pending[0][1](results):
                name = pending.pop(0)[0]
                pid = latest_pids(log_lines(results))[name]
                assert is_process(pid, name, results)
                os.kill(pid, signal.SIGKILL)
            time.sleep(0.1)
        _, stderr = proc.communicate(timeout=max(deadline - time.monotonic(), 1))
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0 and not pending, stderr[-2000:]
    return log_lines(results)


@pytest.mark.system
@pytest.mark.timeout(330)
def test_a_lock_stepped_mission_with_every_process_and_the_router_killed_in_turn_drives_the_undisturbed_path(tmp_path):
    """The simulator first: it goes on from the last step every service had handled."""
    box_mission(tmp_path / "clean")
    names = ["sim_bridge", *(n for n in mission_services("sge") if n != "sim_bridge"), ROUTER.name]

    def ready(k: int, name: str):
        def due(results) -> bool:  # the planner once it has saved a waypoint to restore
            planned = name != "planner" or saved_waypoints(results / "state" / "planner" / "planner.npz") > 0
            return sampler_frames(results) >= 20 * (k + 1) and planned
        return due

    lines = box_mission(tmp_path / "faults", [(name, ready(k, name)) for k, name in enumerate(names)])
    for name in names:
        assert f"[launch] {name} crashed (killed by SIGKILL); restart 1/3 in 0.5 s" in lines
    assert any(line.startswith("[sampler]") and "restored the RNG" in line for line in lines)
    assert any(re.match(r"^\[planner\] .*restored [1-9]\d* waypoints", line) for line in lines)
    resumed = [m for m in map(re.compile(r"^\[sim_bridge\] .*resumed at t=(\S+) s").match, lines) if m]
    assert resumed and float(resumed[-1][1]) > 0, "the restarted simulator did not resume"
    path = [(tmp_path / run / "sim" / "trajectory.csv").read_text() for run in ("clean", "faults")]
    assert path[0] == path[1]  # every step of the robot, as undisturbed
