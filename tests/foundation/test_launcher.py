"""The launcher: services as processes, prefixed logs, restart after kill -9, give up past the limit, nothing left."""

import os
import queue
import re
import signal
import subprocess
import threading

import pytest

from app.launch_config import REPO, ProcessSpec, topology
from app.launcher import Launcher, main, state_folder

from .conftest import PY, free_port, group_members, healthy, loopback_config, process_alive, wait_until


def gone(pid: int) -> bool:
    return not process_alive(pid) and not group_members(pid)


def lines_with(lines: list[str], prefix: str, text: str) -> int:
    return sum(1 for line in list(lines) if line.startswith(prefix) and text in line)


def services_topology(tmp_path, names):
    port = free_port()
    for name in names:
        loopback_config(tmp_path / f"{name}.yaml", port)
    return topology(names, tmp_path, REPO / "deploy/zenoh", f"tcp/127.0.0.1:{port}")


@pytest.mark.integration
def test_restarts_a_killed_service_and_stops_all(tmp_path):
    lines: list[str] = []
    specs = services_topology(tmp_path, ["odometry", "segmentation"])
    assert [s.name for s in specs] == ["router", "odometry", "segmentation"]
    launcher = Launcher(specs, backoff_s=0.2, sink=lines.append)
    seen: set[int] = set()
    try:
        launcher.start()
        seen |= set(launcher.pids().values())
        for name in ("odometry", "segmentation"):
            assert wait_until(lambda n=name: lines_with(lines, f"[{n}]", f"{n} started"), 30), lines
        first = launcher.pids()["odometry"]
        os.kill(first, signal.SIGKILL)
        assert wait_until(lambda: launcher.poll() and launcher.pids().get("odometry", first) != first, 20), lines
        seen |= set(launcher.pids().values())
        assert wait_until(lambda: lines_with(lines, "[odometry]", "odometry started") == 2, 30), lines
        assert lines_with(lines, "[launch]", "odometry crashed (killed by SIGKILL)") == 1
        assert launcher.pids()["segmentation"] in seen and launcher.failed is None
        assert healthy("odometry", tmp_path / "odometry.yaml")
    finally:
        launcher.stop()
    assert len(seen) == 4
    assert all(gone(pid) for pid in seen)


def test_gives_up_past_the_restart_limit_and_stops_the_others():
    lines: list[str] = []
    specs = [
        ProcessSpec("crasher", (PY, "-c", "import sys; print('bad luck'); sys.exit(3)")),
        ProcessSpec("sleeper", (PY, "-c", "import time; time.sleep(120)")),
    ]
    launcher = Launcher(specs, restart_limit=2, backoff_s=0.05, sink=lines.append)
    assert launcher.run(max_seconds=60) == 1
    assert launcher.failed == "crasher"
    assert lines_with(lines, "[crasher]", "bad luck") == 3  # the first run and two restarts
    assert lines_with(lines, "[launch]", "crasher failed for good (exit code 3") == 1
    sleeper = int(re.search(r"started sleeper \(pid (\d+)\)", "\n".join(lines)).group(1))
    assert gone(sleeper)


def test_a_clean_exit_is_final():
    launcher = Launcher([ProcessSpec("once", (PY, "-c", "print('done')"))], sink=lambda _: None)
    launcher.start()
    assert wait_until(lambda: not launcher.poll(), 30)
    assert launcher.children["once"].state == "exited" and launcher.failed is None


def test_stop_kills_what_a_service_started_itself():
    script = "import subprocess, time; subprocess.Popen(['sleep', '120']); print('forked', flush=True); time.sleep(120)"
    lines: list[str] = []
    launcher = Launcher([ProcessSpec("parent", (PY, "-c", script))], grace_s=2.0, sink=lines.append)
    launcher.start()
    pgid = launcher.pids()["parent"]
    assert wait_until(lambda: len(group_members(pgid)) == 2, 30)
    launcher.stop()
    assert wait_until(lambda: group_members(pgid) == [], 5)  # SIGKILL lands asynchronously on the grandchild


def test_cli_rejects_unknown_services_and_missing_configs(tmp_path, capsys):
    assert main(["--services", "no_such_service"]) == 2
    assert "unknown service 'no_such_service'" in capsys.readouterr().err
    assert main(["--services", "odometry", "--config-dir", str(tmp_path)]) == 2
    assert "odometry.yaml" in capsys.readouterr().err


@pytest.mark.integration
def test_cli_sigterm_stops_every_service(tmp_path, spawn):
    port = free_port()
    for name in ("odometry", "segmentation"):
        loopback_config(tmp_path / f"{name}.yaml", port)
    argv = [PY, "-m", "app.launcher", "--services", "odometry,segmentation", "--config-dir", str(tmp_path),
            "--router-listen", f"tcp/127.0.0.1:{port}"]  # fmt: skip
    proc = spawn(argv, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=REPO)
    out: queue.Queue[str] = queue.Queue()
    threading.Thread(target=lambda: [out.put(line) for line in proc.stdout], daemon=True).start()
    lines: list[str] = []

    def started(name: str) -> bool:
        while not out.empty():
            lines.append(out.get())
        return lines_with(lines, f"[{name}]", f"{name} started") > 0

    assert wait_until(lambda: started("odometry") and started("segmentation"), 40), lines
    pids = [int(p) for p in re.findall(r"\[launch\] started \w+ \(pid (\d+)\)", "".join(lines))]
    assert len(pids) == 3  # router, odometry, segmentation
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 0
    assert all(gone(pid) for pid in pids)




def test_the_simulator_stops_before_the_services_its_steps_wait_for(tmp_path):
    """Each process notes when its SIGTERM came; the one that stops first has stopped before the others get one."""
    script = ("import signal, sys, time\n"
              "def stop(*_):\n"
              "    open(sys.argv[1], 'w').write(repr(time.monotonic())); time.sleep(0.5); sys.exit(0)\n"
              "signal.signal(signal.SIGTERM, stop)\n"
              "print('up', flush=True)\n"
              "time.sleep(120)\n")
    specs = [ProcessSpec(name, (PY, "-c", script, str(tmp_path / name)), stops_first=name == "sim")
             for name in ("router", "sim", "planner")]
    lines: list[str] = []
    launcher = Launcher(specs, grace_s=10.0, sink=lines.append)
    launcher.start()
    assert wait_until(lambda: sum(line.endswith("] up") for line in list(lines)) == 3, 30)  # each has its handler
    launcher.stop()
    stopped = {name: float((tmp_path / name).read_text()) for name in ("router", "sim", "planner")}
    assert stopped["sim"] + 0.5 <= min(stopped["router"], stopped["planner"])
    assert [s.stops_first for s in topology(["odometry", "sim_bridge"])] == [False, False, True]


def test_natively_the_services_join_the_router_the_launcher_starts():
    specs = {s.name: s for s in topology(["odometry", "sim_bridge"], router_listen="tcp/127.0.0.1:4321")}
    assert list(specs) == ["router", "odometry", "sim_bridge"]
    assert specs["router"].env == {"SGE_ROUTER_LISTEN": '["tcp/127.0.0.1:4321"]'} and specs["router"].ready_port == 4321
    assert specs["odometry"].env == {"SGE_ODOMETRY_ZENOH__CONNECT": '["tcp/127.0.0.1:4321"]'}
    assert specs["sim_bridge"].env == {"SGE_SIM_BRIDGE_ZENOH__CONNECT": '["tcp/127.0.0.1:4321"]'}
    assert [s.name for s in topology(["odometry"], router_listen=None)] == ["odometry"]


def test_services_that_keep_state_get_the_missions_state_folder(tmp_path):
    names = ["sim_bridge", "planner", "supervisor", "sampler", "validator"]
    specs = {s.name: s for s in topology(names, state_root=tmp_path / "state")}
    assert specs["planner"].env["SGE_PLANNER_STATE_DIR"] == f"{tmp_path}/state/planner"
    assert specs["supervisor"].env["SGE_SUPERVISOR_STATE_DIR"] == f"{tmp_path}/state/supervisor"
    assert specs["sampler"].env["SGE_SAMPLER_STATE_DIR"] == f"{tmp_path}/state/sampler"  # its RNG
    assert specs["sim_bridge"].env["SGE_SIM_BRIDGE_STATE_DIR"] == f"{tmp_path}/state/sim_bridge"  # its last step
    assert not any(k.endswith("_STATE_DIR") for k in specs["validator"].env)


def test_each_launch_is_a_new_mission_unless_a_state_folder_is_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = state_folder(None)
    assert first.is_dir() and first.parts[:2] == ("results", "launch") and first.name == "state"
    assert state_folder(first) == first  # resumed
    (tmp_path / "a-file").write_text("")
    with pytest.raises(ValueError, match="--state"):
        state_folder(tmp_path / "a-file" / "state")
