"""The simulator keeps step with a slow service over real Zenoh: it waits for it to be alive, then
for it to handle each scan before the next step; free-running, the slow service misses scans."""

import json
import subprocess
import time
from pathlib import Path

import pytest

from .conftest import PY, healthy, loopback_config, wait_until

pytestmark = pytest.mark.integration
HERE = Path(__file__).parent
SIM_SECONDS = 4.0  # 20 scans at 5 Hz
WORK_S = 0.1  # per scan, in the follower
FIRST_WORK_S = 3.0  # exact order: the first scan takes longer than a settle query waits (compiling on first use)


def run(tmp_path: Path, spawn, router: int, lockstep: str | None) -> tuple[dict, float, str]:
    sequenced = lockstep == "exact"
    follower_cfg = loopback_config(tmp_path / "follower.yaml", router, work_s=WORK_S, out=str(tmp_path / "follower.json"),
                                   sequenced=sequenced, first_work_s=FIRST_WORK_S if sequenced else 0.0)
    sim_cfg = loopback_config(
        tmp_path / "sim.yaml", router, world="box", real_time_factor=40.0, max_sim_time=SIM_SECONDS,
        camera_enabled=False, explorable_volume=False, results_dir=str(tmp_path / "sim"), cache_dir=str(tmp_path / "cache"),
        lidar={"columns": 90}, sequenced=sequenced,
        lockstep={"services": ["follower"], "order": lockstep} if lockstep else {"services": []},
    )  # fmt: skip
    def start_sim():
        return spawn([PY, "-m", "sim_bridge", "--config", str(sim_cfg), "--max-seconds", "60"],
                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    started = time.monotonic()
    if lockstep is not None:  # the simulator is up first: its clock must wait for the follower
        sim = start_sim()
        time.sleep(1.5)
    follower = spawn([PY, str(HERE / "slow_follower.py"), "--config", str(follower_cfg), "--max-seconds", "60"],
                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if lockstep is None:  # the follower is up first, so that it could see every scan
        assert wait_until(lambda: healthy("follower", follower_cfg), 30)
        sim = start_sim()
    results = tmp_path / "sim" / "metrics.json"
    assert wait_until(lambda: results.is_file() and json.loads(results.read_text()).get("sim_time", 0) >= SIM_SECONDS - 0.05, 60)
    elapsed = time.monotonic() - started
    time.sleep(4 * WORK_S)
    follower.terminate()
    sim.terminate()
    sim_log = sim.communicate(timeout=20)[1]
    assert follower.wait(timeout=20) == 0 and sim.returncode == 0, sim_log[-2000:]
    return json.loads((tmp_path / "follower.json").read_text()), elapsed, sim_log


@pytest.mark.parametrize("order", ["exact", "settle"])
def test_lockstep_waits_for_the_slow_service_and_it_misses_no_scan(tmp_path, spawn, router, order):
    follower, elapsed, sim_log = run(tmp_path, spawn, router, lockstep=order)
    stamps = follower["stamps"]
    assert stamps[0] == pytest.approx(0.2)  # the first scan: the clock did not run before the follower was up
    assert len(stamps) == round(SIM_SECONDS * 5)  # every scan of the run, one after the other
    assert stamps == sorted(stamps) and not any(k.startswith("overwritten") for k in follower["counters"])
    assert elapsed >= len(stamps) * WORK_S  # the simulator waited for the work, at the cost of its rate
    assert "did not answer" not in sim_log  # not even for the slow first scan (exact order)


def test_free_running_the_slow_service_misses_scans(tmp_path, spawn, router):
    follower, _, _ = run(tmp_path, spawn, router, lockstep=None)
    assert len(follower["stamps"]) < round(SIM_SECONDS * 5) - 2
