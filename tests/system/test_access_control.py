"""The router's access control (app/access.py, deploy/zenoh/router-secure.json5) with real certificates
from ``make certs``, a real router and real clients on 127.0.0.1: a client without a certificate of the
CA cannot join; one with another service's certificate cannot put a goal or a configuration update; the
router logs each refusal; the identities allowed to are heard."""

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

from app import access
from app.bridges.recording import Report, read_recording
from app.mission.cli import free_port
from schemas.exploration import NavGoal
from schemas.geometry import Vector3
from schemas.keys import CONFIG, NAV_GOAL
from schemas.system import ConfigUpdate
from sge.bus.session import TransportError, ZenohBus, open_session
from sge.settings import TlsSettings, ZenohSettings

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.system, pytest.mark.skipif(not shutil.which("openssl"), reason="needs openssl (CI has it)")]


@pytest.fixture(scope="module")
def tls(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("tls")
    subprocess.run(["bash", str(REPO / "deploy/certs.sh"), str(out)], check=True, capture_output=True, timeout=120,
                   env=dict(os.environ, SGE_CERT_HOSTS="localhost 127.0.0.1"))
    # A stranger's CA, and a certificate from it that claims to be the supervisor.
    subprocess.run(["bash", str(REPO / "deploy/certs.sh"), str(out / "stranger")], check=True, capture_output=True,
                   timeout=120, env=dict(os.environ, SGE_CERT_IDENTITIES="supervisor"))
    return out


@pytest.fixture(scope="module")
def router(tls, tmp_path_factory):
    folder = tmp_path_factory.mktemp("router")
    tls_port, tcp_port = free_port(), free_port()
    config = folder / "router.json5"
    config.write_text(access.render(access.router_config(str(tls), [f"tls/127.0.0.1:{tls_port}", f"tcp/127.0.0.1:{tcp_port}"])))
    log = folder / "router.log"
    proc = subprocess.Popen([sys.executable, "-m", "sge.router", "--config", str(config)], cwd=REPO,
                            stdout=subprocess.DEVNULL, stderr=open(log, "w"), start_new_session=True)
    deadline = time.monotonic() + 30
    while "listening" not in log.read_text():
        assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
        time.sleep(0.1)
    yield f"tls/127.0.0.1:{tls_port}", f"tcp/127.0.0.1:{tcp_port}", log
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(timeout=30)


def bus_as(identity: str, tls: Path, endpoint: str) -> ZenohBus:
    return ZenohBus("robot", access.client_settings(identity, tls, endpoint))


def heard(bus: ZenohBus, topic, service: str | None = None) -> list:
    out: list = []
    bus.subscribe(topic, out.append, service=service)
    return out


def spin(buses: list[ZenohBus], seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for bus in buses:
            bus.spin(lambda: False, max_seconds=0.05)


def spin_until(buses: list[ZenohBus], done, timeout: float = 10.0) -> None:
    """Until ``done()`` (the controls heard), then half a second more for anything that should not be."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not done():
        spin(buses, 0.1)
    spin(buses, 0.5)


def goal(goal_id: int) -> NavGoal:
    return NavGoal(goal_id=goal_id, position=Vector3(x=5.0, y=5.0, z=0.0))


def router_log_says(log: Path, text: str, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while text not in log.read_text():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


def test_only_the_supervisor_puts_goals_and_only_the_operator_configuration(router, tls):
    endpoint, _, log = router
    robot = bus_as("sim_bridge", tls, endpoint)  # the simulator hears goals
    planner = bus_as("planner", tls, endpoint)
    supervisor = bus_as("supervisor", tls, endpoint)
    operator = bus_as("operator", tls, endpoint)
    buses = [robot, planner, supervisor, operator]
    try:
        goals = heard(robot, NAV_GOAL)
        updates = heard(supervisor, CONFIG, service="supervisor")
        spin(buses, 1.0)  # the subscriptions reach the router
        planner.publish(NAV_GOAL, goal(666))  # spoofed goals
        operator.publish(NAV_GOAL, goal(667))
        planner.publish(CONFIG, ConfigUpdate(service="supervisor", values={"state_dir": "/tmp/evil"}), service="supervisor")
        spin(buses, 0.5)
        supervisor.publish(NAV_GOAL, goal(1))
        operator.publish(CONFIG, ConfigUpdate(service="supervisor", values={"diagnostics_period_s": 2.0}), service="supervisor")
        spin_until(buses, lambda: goals and updates)
    finally:
        for bus in buses:
            bus.close()
    assert [g.goal_id for g in goals] == [1]
    assert [u.values for u in updates] == [{"diagnostics_period_s": 2.0}]
    for line in ("refused: sge-planner may not put on sge/robot/nav/goal",
                 "refused: sge-operator may not put on sge/robot/nav/goal",
                 "refused: sge-planner may not put on sge/robot/config/supervisor"):
        assert router_log_says(log, line), log.read_text()[-3000:]
    text = log.read_text()
    assert "sge-supervisor may not" not in text and "sge-sim_bridge may not" not in text, text[-3000:]


def joins(settings: ZenohSettings) -> bool:
    try:
        session = open_session(settings)
    except TransportError:
        return False
    session.close()
    return True


def stranger(endpoint: str, tls: TlsSettings, config: Path) -> ZenohSettings:
    # Give up after 3 s instead of waiting for the router for good.
    config.write_text(json.dumps({"connect": {"timeout_ms": 3000, "exit_on_failure": True}}))
    return ZenohSettings(mode="client", connect=[endpoint], config_file=config, tls=tls, shared_memory=False)


def test_a_client_without_a_certificate_of_the_ca_cannot_join(router, tls, tmp_path):
    endpoint, _, log = router
    config = tmp_path / "client.json5"
    assert joins(access.client_settings("planner", tls, endpoint))  # the control: a certificate of the CA
    assert not joins(stranger(endpoint, TlsSettings(root_ca_certificate=tls / "ca.pem"), config))
    assert router_log_says(log, "refused a TLS session: peer sent no certificates"), log.read_text()[-3000:]
    other = tls / "stranger"
    assert not joins(stranger(endpoint, TlsSettings(root_ca_certificate=tls / "ca.pem", enable_mtls=True,
                                                    certificate=other / "supervisor-cert.pem",
                                                    private_key=other / "supervisor-key.pem"), config))
    assert router_log_says(log, "refused a TLS session: invalid peer certificate"), log.read_text()[-3000:]


def test_a_session_on_the_loopback_tcp_listener_may_do_nothing(router, tls):
    endpoint, loopback, log = router
    robot = bus_as("sim_bridge", tls, endpoint)
    anonymous = ZenohBus("robot", ZenohSettings(mode="client", connect=[loopback], shared_memory=False))
    supervisor = bus_as("supervisor", tls, endpoint)
    buses, anonymous_id = [robot, anonymous, supervisor], anonymous.session_id()
    try:
        goals = heard(robot, NAV_GOAL)
        overheard = heard(anonymous, NAV_GOAL)
        spin(buses, 1.0)
        anonymous.publish(NAV_GOAL, goal(666))
        spin(buses, 0.5)
        supervisor.publish(NAV_GOAL, goal(2))
        spin_until(buses, lambda: goals)
    finally:
        for bus in buses:
            bus.close()
    assert [g.goal_id for g in goals] == [2]
    assert [g.goal_id for g in overheard] == [666]  # only its own, delivered inside its session
    assert router_log_says(log, f"refused: zid {anonymous_id} may not put on sge/robot/nav/goal"), log.read_text()[-3000:]


def test_the_committed_router_config_is_what_sge_acl_writes():
    assert (REPO / "deploy/zenoh/router-secure.json5").read_text() == access.render(access.router_config())


def test_every_topic_has_its_publishers_and_every_identity_a_certificate():
    assert set(access.PUBLISHERS) | set(access.OWN) == set(access.TOPICS)
    script = (REPO / "deploy/certs.sh").read_text()
    default = script.split('SGE_CERT_IDENTITIES:-', 1)[1].split('}', 1)[0].split()
    assert default == list(access.IDENTITIES)


def test_sge_config_sends_an_update_as_the_operator(router, tls):
    endpoint, _, log = router
    service = bus_as("supervisor", tls, endpoint)
    service.declare_alive("supervisor")
    updates = heard(service, CONFIG, service="supervisor")
    try:
        cli = subprocess.Popen([sys.executable, "-m", "app.cli", "config", "supervisor", "boundary.box=[0, 0, -1, 9, 9, 3]",
                                "diagnostics_period_s=2", "--tls", str(tls), "--connect", endpoint],
                               cwd=REPO, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 30
        while cli.poll() is None and time.monotonic() < deadline:
            spin([service], 0.1)
        spin([service], 0.5)
        assert cli.wait(timeout=5) == 0, cli.stderr.read()
    finally:
        service.close()
    assert [u.values for u in updates] == [{"boundary": {"box": [0, 0, -1, 9, 9, 3]}, "diagnostics_period_s": 2}]


def test_a_whole_mission_runs_under_the_access_control_with_nothing_refused(tls, tmp_path):
    """sge run --tls: every process a TLS client with its own certificate, the router with the policy."""
    results = tmp_path / "mission"
    done = subprocess.run([sys.executable, "-m", "app.cli", "run", "--world", "box", "--budget", "40", "--tls", str(tls),
                           "--results", str(results)], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    log = (results / "services.log").read_text()
    assert "access control on" in log and "refused 0 messages" in log, log[-3000:]
    assert "refused:" not in log and "refused a TLS session" not in log, log[-3000:]
    metrics = json.loads((results / "metrics.json").read_text())
    assert metrics["coverage"] > 50 and metrics["visited"] > 5, metrics


def test_sge_record_joins_as_the_recorder_and_records_the_supervisors_goals(router, tls, tmp_path):
    endpoint, _, _ = router
    out = tmp_path / "goals.mcap"
    recorder = subprocess.Popen([sys.executable, "-m", "app.cli", "record", str(out), "--tls", str(tls), "--connect",
                                 endpoint, "--max-seconds", "15"], cwd=REPO, stderr=subprocess.PIPE, text=True)
    supervisor = bus_as("supervisor", tls, endpoint)
    try:
        deadline = time.monotonic() + 30
        while "recorder" not in supervisor.alive(timeout=0.5):
            assert recorder.poll() is None and time.monotonic() < deadline, recorder.stderr.read()[-3000:]
        time.sleep(1.0)  # its subscription reaches the router
        for goal_id in (1, 2, 3):
            supervisor.publish(NAV_GOAL, goal(goal_id))
        assert recorder.wait(timeout=60) == 0, recorder.stderr.read()[-3000:]
    finally:
        supervisor.close()
    recorded = [r.msg.goal_id for r in read_recording(out, Report()) if r.topic is NAV_GOAL]
    assert recorded == [1, 2, 3]
