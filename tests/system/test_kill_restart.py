"""A mission survives ``kill -9`` of its planner: the launcher restarts it and it resumes from its state."""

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
