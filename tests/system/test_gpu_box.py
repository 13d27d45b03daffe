"""Segmentation on a "GPU box": its own network namespace, joined to the robot's by a veth pair, a Zenoh
client of the robot's router over mutual TLS with certificates from ``make certs``. The mission completes
across the link; with the link down for 10 s the sampler draws no goal from stale labels, and labels and
goals are back within 5 s after it returns."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
ROBOT_IP, GPU_IP, TLS_PORT = "10.231.7.1", "10.231.7.2", 7448
OBSERVER_ENDPOINT = "tcp/127.0.0.1:7447"  # the router's extra loopback listener, inside the robot's namespace
OUTAGE_S, RECOVERY_S = 10.0, 5.0
STALE_S = 3.0  # sim seconds: older than this, a goal after the outage came from labels of before it

pytestmark = [
    pytest.mark.system,
    pytest.mark.skipif(os.geteuid() != 0 or not shutil.which("ip") or not shutil.which("openssl"),
                       reason="needs root, iproute2 and openssl (CI has them)"),
]


def sh(*argv: str) -> None:
    subprocess.run(argv, check=True, capture_output=True, timeout=30)


@pytest.fixture
def namespaces():
    """Two namespaces, robot and gpu, joined by a veth pair; removed afterwards."""
    tag = str(os.getpid())[-5:]
    robot, gpu = f"sge-robot-{tag}", f"sge-gpu-{tag}"
    veth_r, veth_g = f"vr{tag}", f"vg{tag}"
    for ns in (robot, gpu):
        sh("ip", "netns", "add", ns)
        sh("ip", "-n", ns, "link", "set", "lo", "up")
    sh("ip", "link", "add", veth_r, "netns", robot, "type", "veth", "peer", "name", veth_g, "netns", gpu)
    sh("ip", "-n", robot, "addr", "add", f"{ROBOT_IP}/24", "dev", veth_r)
    sh("ip", "-n", gpu, "addr", "add", f"{GPU_IP}/24", "dev", veth_g)
    for ns, dev in ((robot, veth_r), (gpu, veth_g)):
        sh("ip", "-n", ns, "link", "set", dev, "up")
    yield robot, gpu, veth_r
    for ns in (robot, gpu):
        subprocess.run(["ip", "netns", "del", ns], capture_output=True)


def router_config(tls: Path, path: Path) -> Path:
    path.write_text(json.dumps({
        "mode": "router",
        "listen": {"endpoints": [f"tls/{ROBOT_IP}:{TLS_PORT}", OBSERVER_ENDPOINT]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": {
            "root_ca_certificate": str(tls / "ca.pem"), "listen_certificate": str(tls / "router-cert.pem"),
            "listen_private_key": str(tls / "router-key.pem"), "enable_mtls": True}}},
    }))
    return path


def gpu_env(tls: Path) -> dict[str, str]:
    prefix = "SGE_SEGMENTATION_"
    return dict(os.environ, **{
        f"{prefix}MODE": "model", f"{prefix}ZENOH__CONFIG_FILE": str(REPO / "deploy/zenoh/gpu-client.json5"),
        f"{prefix}ZENOH__MODE": "client", f"{prefix}ZENOH__CONNECT": json.dumps([f"tls/{ROBOT_IP}:{TLS_PORT}"]),
        f"{prefix}ZENOH__LISTEN": "[]", f"{prefix}ZENOH__SHARED_MEMORY": "false",
        f"{prefix}ZENOH__TLS__ROOT_CA_CERTIFICATE": str(tls / "ca.pem"),
        f"{prefix}ZENOH__TLS__CERTIFICATE": str(tls / "segmentation-cert.pem"),
        f"{prefix}ZENOH__TLS__PRIVATE_KEY": str(tls / "segmentation-key.pem"), f"{prefix}ZENOH__TLS__ENABLE_MTLS": "true",
    })


def read(path: Path) -> list[dict]:
    """The observer's events so far (none before it has opened its file)."""
    text = path.read_text() if path.is_file() else ""
    return [json.loads(line) for line in text.splitlines() if line.endswith("}")]


def test_segmentation_on_another_host_over_mutual_tls_survives_a_link_outage(namespaces, tmp_path):
    robot, gpu, veth = namespaces
    tls = tmp_path / "tls"
    subprocess.run(["bash", str(REPO / "deploy/certs.sh"), str(tls)], check=True, capture_output=True,
                   env=dict(os.environ, SGE_CERT_HOSTS=ROBOT_IP), timeout=60)
    in_robot, in_gpu = ["ip", "netns", "exec", robot], ["ip", "netns", "exec", gpu]
    results, events = tmp_path / "mission", tmp_path / "events.jsonl"
    procs = []
    try:
        mission = subprocess.Popen(
            [*in_robot, sys.executable, "-m", "app.cli", "run", "--world", "box", "--budget", "480", "--rtf", "2",
             "--lockstep", "off", "--segmentation", "model", "--remote", "segmentation",
             "--router-config", str(router_config(tls, tmp_path / "router.json5")), "--results", str(results)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
        procs.append(mission)
        procs.append(subprocess.Popen([*in_gpu, sys.executable, "-m", "services.segmentation"], env=gpu_env(tls),
                                      stdout=subprocess.DEVNULL, stderr=open(tmp_path / "gpu.log", "w"),
                                      start_new_session=True))
        procs.append(subprocess.Popen([*in_robot, sys.executable, str(REPO / "tests/system/bus_observer.py"),
                                       str(events), OBSERVER_ENDPOINT], start_new_session=True))
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and sum(e["topic"] == "candidates" for e in read(events)) < 20:
            assert mission.poll() is None, mission.stderr.read()[-3000:]
            time.sleep(0.5)
        assert sum(e["topic"] == "candidates" for e in read(events)) >= 20, (tmp_path / "gpu.log").read_text()[-2000:]
        sh("ip", "-n", robot, "link", "set", veth, "down")
        down = time.time()
        time.sleep(OUTAGE_S)
        sh("ip", "-n", robot, "link", "set", veth, "up")
        up = time.time()
        _, err = mission.communicate(timeout=600)
        assert mission.returncode == 0, err[-3000:]
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(timeout=30)
    metrics = json.loads((results / "metrics.json").read_text())
    assert metrics["complete"] and metrics["coverage"] > 90, metrics["end"]
    log = read(events)
    labels = [e for e in log if e["topic"] == "labels"]
    goals = [e for e in log if e["topic"] == "candidates"]
    assert not [e for e in labels + goals if down + 1.0 < e["wall"] < up], "messages crossed a link that was down"
    # No goal from stale labels: one from labels of before the outage would be ~20 s of sim time old
    # (10 s at 2x); a busy sampler is late by a fraction of that.
    late = max(e["clock"] - e["stamp"] for e in goals if e["wall"] > up and e["clock"] >= 0)
    assert late < STALE_S, late
    after = [e for e in labels if e["wall"] > up]
    fresh = [e for e in after if 0 <= e["clock"] - e["stamp"] < STALE_S]
    labels_back = min(e["wall"] for e in fresh) - up
    goals_back = min(e["wall"] for e in goals if e["wall"] > up) - up
    print(f"fresh labels back {labels_back:.2f} s and goals {goals_back:.2f} s after the link; "
          f"{len(after) - len(fresh)} stale labels arrived after it; goals at most {late:.2f} s late; "
          f"coverage {metrics['coverage']:.1f} %")
    assert labels_back < RECOVERY_S and goals_back < RECOVERY_S
