"""``make test-deploy``: the compose topology in real containers (not in ``make test``: it needs a Docker
daemon and the image, which ``make test-deploy`` starts and builds).

One mission in the simulator's box world, all services in containers behind the router: every
container healthy; the sampler swapped mid-mission for one with other coefficients (only its
container recreated, and what it publishes follows the new ones); the planner restarted and resuming
from the state volume; the mission complete with no container restarted by a crash; after ``down``
and ``up`` the supervisor resumes from the same volume; ``down -v`` leaves nothing behind. Then the GPU
box's compose file, run here with the CPU image, joins the robot's router over mutual TLS, with the robot
under docker-compose.secure.yml (every container over TLS with its own certificate, the router's access
control refusing a goal put with the planner's certificate, and saying so in its log).
"""

from __future__ import annotations

import json
import os
import shlex
import subprocess
import threading
import time
from pathlib import Path

import pytest
import yaml

from app import access
from schemas.exploration import NavGoal
from schemas.geometry import Vector3
from schemas.keys import CANDIDATES, LABELS, METRICS, NAV_GOAL, PROGRESS
from sge.bus.session import ZenohBus
from sge.settings import ZenohSettings

REPO = Path(__file__).resolve().parents[2]
PROJECT = "sgedeploytest"
GPU_PROJECT = f"{PROJECT}-gpu"
SWAPPED_M = 3  # the sampler's pixels per frame after the swap (the default is 8)
MISSION_TIMEOUT_S = 900

pytestmark = pytest.mark.timeout(1800)  # a mission at real time, not pyproject's 300 s for a test


def compose_command() -> list[str]:
    if os.environ.get("SGE_COMPOSE"):
        return shlex.split(os.environ["SGE_COMPOSE"])
    plugin = subprocess.run(["docker", "compose", "version"], capture_output=True).returncode == 0
    return ["docker", "compose"] if plugin else ["docker-compose"]


def compose(*args: str, files: tuple[Path, ...] = (), project: str = PROJECT, base: Path | None = None,
            timeout: float = 300) -> str:
    argv = [*compose_command(), "-p", project, "-f", str(base or REPO / "docker-compose.yml")]
    argv += [a for f in files for a in ("-f", str(f))]
    done = subprocess.run([*argv, *args], cwd=REPO, capture_output=True, text=True, timeout=timeout)
    assert done.returncode == 0, f"{shlex.join(args)}: {done.stderr[-2000:]}"
    return done.stdout + done.stderr


def docker(*args: str) -> str:
    return subprocess.run(["docker", *args], capture_output=True, text=True, check=True, timeout=60).stdout


def containers(project: str = PROJECT) -> dict[str, dict]:
    """A project's containers by compose service: id, health, restart count."""
    ids = docker("ps", "-aq", "--filter", f"label=com.docker.compose.project={project}").split()
    if not ids:
        return {}
    out = {}
    for c in json.loads(docker("inspect", *ids)):
        health = c["State"].get("Health", {}).get("Status", "none")
        out[c["Config"]["Labels"]["com.docker.compose.service"]] = {
            "id": c["Id"], "health": health, "restarts": c["RestartCount"], "running": c["State"]["Running"]}
    return out


def wait_for(what: str, predicate, timeout: float, every: float = 1.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    pytest.fail(f"timed out after {timeout:.0f} s waiting for {what}")


def all_healthy(names: set[str], project: str = PROJECT) -> bool:
    now = containers(project)
    return names <= set(now) and all(now[n]["health"] == "healthy" for n in names)


class Observer:
    """A Zenoh client of the router's published port: candidates (wall time, size), progress, metrics."""

    def __init__(self, settings: ZenohSettings | None = None):
        self.bus = ZenohBus("robot", settings or ZenohSettings(mode="client", connect=["tcp/127.0.0.1:7447"], listen=[],
                                                               shared_memory=False))
        self.candidates: list[tuple[float, int]] = []
        self.labels: list[bool] = []  # per label image: carries a confidence (the model's, not the oracle's)
        self.progress = None
        self.metrics = None
        self.bus.subscribe(CANDIDATES, lambda m: self.candidates.append((time.monotonic(), len(m.points))))
        self.bus.subscribe(LABELS, lambda m: self.labels.append(m.confidence is not None))
        self.bus.subscribe(PROGRESS, lambda m: setattr(self, "progress", m))
        self.bus.subscribe(METRICS, lambda m: setattr(self, "metrics", m))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self.bus.spin, args=(self._stop.is_set,), daemon=True)
        self._thread.start()

    def sizes_since(self, t: float) -> list[int]:
        return [n for wall, n in list(self.candidates) if wall > t]

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self.bus.close()


@pytest.fixture
def project(tmp_path):
    assert subprocess.run(["docker", "image", "inspect", "sge:latest"], capture_output=True).returncode == 0, \
        "no sge:latest image: run make image (make test-deploy does)"
    compose("down", "-v", "--remove-orphans")
    yield tmp_path
    logs = REPO / "results/deploy/compose.log"
    logs.parent.mkdir(parents=True, exist_ok=True)
    logs.write_text(compose("--profile", "sim", "logs", "--no-color"))
    if (tmp_path / "gpu-box.yml").exists():
        compose("down", "-v", "--remove-orphans", project=GPU_PROJECT, base=tmp_path / "gpu-box.yml")
    compose("--profile", "sim", "down", "-v", "--remove-orphans")


def test_a_mission_in_containers_with_a_service_swapped_and_one_restarted(project):
    swap = project / "swap-sampler.yml"
    swap.write_text(f"services:\n  sampler:\n    environment:\n      SGE_SAMPLER_M: \"{SWAPPED_M}\"\n")
    started = time.monotonic()
    compose("--profile", "sim", "up", "-d")
    names = {"router", "sim_bridge", "odometry", "segmentation", "sampler", "validator", "planner", "supervisor"}
    wait_for("every container healthy", lambda: all_healthy(names), timeout=180)
    print(f"all {len(names)} containers healthy {time.monotonic() - started:.0f} s after up")

    observer = Observer()
    try:
        before = wait_for("candidates from the first sampler",
                          lambda: (s := observer.sizes_since(0)) and len(s) >= 20 and s, timeout=120)
        assert max(before) > SWAPPED_M, f"the default sampler (m 8) drew at most {max(before)} pixels a frame"

        ids = {n: c["id"] for n, c in containers().items()}
        compose("up", "-d", "--no-deps", "--force-recreate", "sampler", files=(swap,))
        swapped_at = time.monotonic()
        after_swap = {n: c["id"] for n, c in containers().items()}
        assert after_swap["sampler"] != ids["sampler"], "the sampler was not recreated"
        assert {n: i for n, i in after_swap.items() if n != "sampler"} == {n: i for n, i in ids.items() if n != "sampler"}
        after = wait_for("candidates from the swapped sampler",
                         lambda: len(s := observer.sizes_since(swapped_at)) >= 20 and s, timeout=180)
        assert max(after) <= SWAPPED_M, f"after the swap a frame had {max(after)} pixels, more than m {SWAPPED_M}"

        compose("restart", "planner")
        wait_for("the planner healthy again", lambda: all_healthy({"planner"}), timeout=120)
        assert "restored" in compose("logs", "--no-color", "planner"), "the restarted planner did not resume its state"

        wait_for("the mission complete", lambda: observer.progress is not None and observer.progress.complete,
                 timeout=MISSION_TIMEOUT_S, every=2.0)
        coverage = observer.metrics.coverage if observer.metrics is not None else float("nan")
        print(f"complete: {observer.progress.reason}; coverage {coverage:.1f} %, "
              f"{observer.progress.visited} visited, {observer.progress.failed} failed")
    finally:
        observer.close()
    assert {n: c["restarts"] for n, c in containers().items() if c["restarts"]} == {}

    compose("--profile", "sim", "down")
    compose("up", "-d", "supervisor")
    wait_for("the supervisor healthy after down and up", lambda: all_healthy({"router", "supervisor"}), timeout=180)
    logs = compose("logs", "--no-color", "supervisor")
    assert "resumed mission: state complete" in logs, logs[-2000:]

    compose("--profile", "sim", "down", "-v", "--remove-orphans")
    label = f"label=com.docker.compose.project={PROJECT}"
    assert docker("ps", "-aq", "--filter", label).split() == []
    assert docker("volume", "ls", "-q", "--filter", label).split() == []
    assert docker("network", "ls", "-q", "--filter", label).split() == []


def gpu_box_file(folder: Path, tls: Path) -> Path:
    """deploy/docker-compose.gpu.yml as compose reads it, made to run here: the CPU image, no GPU
    reservation, this test's certificates, on the robot project's network as its link."""
    rendered = subprocess.run([*compose_command(), "-f", str(REPO / "deploy/docker-compose.gpu.yml"), "config"],
                              env={**os.environ, "SGE_ROBOT_ROUTER": "tls/router:7448"}, cwd=REPO,
                              capture_output=True, text=True, check=True).stdout
    doc = yaml.safe_load(rendered)
    box = doc["services"]["segmentation"]
    box.pop("deploy")
    box.pop("build")
    box.update(image="sge:latest", volumes=[f"{tls}:/etc/sge/tls:ro"])
    box["environment"].update(SGE_SEGMENTATION_DEVICE="cpu", SGE_SEGMENTATION_CONFIDENCE="true")  # confidence: the model's mark
    doc["networks"] = {"default": {"external": True, "name": f"{PROJECT}_default"}}
    path = folder / "gpu-box.yml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_the_gpu_box_joins_a_robot_under_mutual_tls_and_access_control(project, monkeypatch):
    tls = project / "tls"
    subprocess.run(["bash", str(REPO / "deploy/certs.sh"), str(tls)], env={**os.environ, "SGE_CERT_HOSTS": "router 127.0.0.1"},
                   check=True, capture_output=True)
    for pem in tls.glob("*.pem"):
        pem.chmod(0o644)  # the containers' user (uid 1000) reads them; they are this test's only
    monkeypatch.setenv("SGE_TLS_DIR", str(tls))
    robot = (REPO / "deploy/docker-compose.secure.yml",)
    compose("--profile", "sim", "up", "-d", "--scale", "segmentation=0", files=robot)
    wait_for("the robot's containers healthy", lambda: all_healthy({"router", "sim_bridge", "sampler", "supervisor"}),
             timeout=180)

    gpu = gpu_box_file(project, tls)
    compose("up", "-d", project=GPU_PROJECT, base=gpu)
    wait_for("the GPU box's segmentation healthy over TLS",
             lambda: all_healthy({"segmentation"}, project=GPU_PROJECT), timeout=180)
    observer = Observer(access.client_settings("monitor", tls, "tls/127.0.0.1:7448"))
    spoofer = ZenohBus("robot", access.client_settings("planner", tls, "tls/127.0.0.1:7448"))
    try:
        labels = wait_for("labels from the GPU box", lambda: len(observer.labels) >= 10 and observer.labels, timeout=120)
        assert all(labels), "labels without confidence: the oracle, not the GPU box's model"
        wait_for("candidates drawn from them", lambda: len(observer.sizes_since(0)) >= 5, timeout=120)
        spoofer.publish(NAV_GOAL, NavGoal(goal_id=666, position=Vector3(x=50.0, y=50.0, z=0.0)))
        wait_for("the router's refusal of a goal from the planner's certificate",
                 lambda: "refused: sge-planner may not put on sge/robot/nav/goal" in compose("logs", "--no-color", "router"),
                 timeout=30)
    finally:
        spoofer.close()
        observer.close()
    assert "segmentation" not in containers(), "the robot runs a segmentation of its own"
    logs = compose("logs", "--no-color", project=GPU_PROJECT, base=gpu)
    assert "model fast_scnn.pt on cpu" in logs, logs[-2000:]
