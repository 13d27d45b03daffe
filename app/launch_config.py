"""The topology as commands: the one mapping from the service table to native and container argv.

Natively a service runs as ``<python> -m <module> --config deploy/config/<name>.yaml``; in a
container the same argv reads ``python -m <module> --config /etc/sge/<name>.yaml``. Only the
interpreter and the config prefix differ, and ``to_container`` turns the first into the second, so
the launcher and docker-compose.yml are checked against each other by a test.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from app.services import ROUTER, ServiceSpec, spec

REPO = Path(__file__).resolve().parents[1]
NATIVE_CONFIG_DIR = Path("deploy/config")
NATIVE_ZENOH_DIR = Path("deploy/zenoh")
CONTAINER_CONFIG_DIR = "/etc/sge"
CONTAINER_ZENOH_DIR = "/etc/sge/zenoh"
CONTAINER_PYTHON = "python"
CONTAINER_STATE_DIR = "/var/lib/sge/state"  # the compose file's named volume `state`

ROUTER_PORT = 7447
NATIVE_ROUTER_LISTEN = f"tcp/127.0.0.1:{ROUTER_PORT}"  # what deploy/config/*.yaml connect to


@dataclass(frozen=True)
class ProcessSpec:
    """One process for the launcher: a name for its log prefix, its argv and extra environment."""

    name: str
    argv: tuple[str, ...]
    env: Mapping[str, str] = field(default_factory=dict)
    cwd: str | None = None
    ready_port: int | None = None  # start the next process only once 127.0.0.1:<port> accepts connections
    # Stopped before the others: the simulator, whose last step would otherwise wait for a service that is stopping.
    stops_first: bool = False


def command(service: ServiceSpec, python: str, config_dir: str, zenoh_dir: str) -> list[str]:
    if service.name == ROUTER.name:
        return [python, "-m", service.module, "--config", f"{zenoh_dir}/router.json5"]
    return [python, "-m", service.module, "--config", f"{config_dir}/{service.name}.yaml"]


def native_command(
    service: ServiceSpec, config_dir: Path = NATIVE_CONFIG_DIR, zenoh_dir: Path = NATIVE_ZENOH_DIR
) -> list[str]:
    return command(service, sys.executable, str(config_dir), str(zenoh_dir))


def container_command(service: ServiceSpec) -> list[str]:
    return command(service, CONTAINER_PYTHON, CONTAINER_CONFIG_DIR, CONTAINER_ZENOH_DIR)


def healthcheck_command(service: ServiceSpec) -> list[str]:
    """What compose runs to ask whether the service is alive (its liveliness token on the bus)."""
    if service.name == ROUTER.name:
        return [CONTAINER_PYTHON, "-m", "sge.health", "router", "--connect", f"tcp/127.0.0.1:{ROUTER_PORT}"]
    return [CONTAINER_PYTHON, "-m", "sge.health", service.name, "--config", f"{CONTAINER_CONFIG_DIR}/{service.name}.yaml"]


def to_container(argv: list[str], config_dir: Path = NATIVE_CONFIG_DIR, zenoh_dir: Path = NATIVE_ZENOH_DIR) -> list[str]:
    """A native argv as the container runs it: interpreter ``python``, configs under /etc/sge."""
    prefixes = [(str(zenoh_dir) + "/", CONTAINER_ZENOH_DIR + "/"), (str(config_dir) + "/", CONTAINER_CONFIG_DIR + "/")]
    out = [CONTAINER_PYTHON if argv[0] == sys.executable else argv[0]]
    for arg in argv[1:]:
        for native, container in prefixes:
            if arg.startswith(native):
                arg = container + arg[len(native) :]
                break
        out.append(arg)
    return out


def to_native_path(container_path: str) -> Path:
    """A path the compose file names inside the container, as the repository file it comes from."""
    for container, native in ((CONTAINER_ZENOH_DIR, NATIVE_ZENOH_DIR), (CONTAINER_CONFIG_DIR, NATIVE_CONFIG_DIR)):
        if container_path == container or container_path.startswith(container + "/"):
            return REPO / native / container_path[len(container) :].lstrip("/")
    raise ValueError(f"{container_path} is not under {CONTAINER_CONFIG_DIR}")


def native_env(service: ServiceSpec, router_listen: str = NATIVE_ROUTER_LISTEN) -> dict[str, str]:
    """Environment beyond the config file: the router listens where the services connect to."""
    if service.name == ROUTER.name:
        return {"SGE_ROUTER_LISTEN": json.dumps([router_listen])}
    return {f"SGE_{service.name.upper()}_ZENOH__CONNECT": json.dumps([router_listen])}


def client_env(service: ServiceSpec, endpoint: str = f"tcp/router:{ROUTER_PORT}") -> dict[str, str]:
    """Behind a router (compose, the GPU box) a service is a Zenoh client of it."""
    prefix = f"SGE_{service.name.upper()}_ZENOH__"
    return {f"{prefix}MODE": "client", f"{prefix}CONNECT": json.dumps([endpoint]), f"{prefix}LISTEN": "[]"}


def state_env(service: ServiceSpec, state_root: str | Path) -> dict[str, str]:
    """A service that keeps state keeps it in ``<state_root>/<name>``; the others need nothing."""
    return {f"SGE_{service.name.upper()}_STATE_DIR": f"{state_root}/{service.name}"} if service.keeps_state else {}


def container_env(service: ServiceSpec) -> dict[str, str]:
    """A compose service's environment: a client of the router, keeping its state on the state volume."""
    return client_env(service) | state_env(service, CONTAINER_STATE_DIR) | dict(service.in_container)


def port_of(endpoint: str) -> int:
    return int(endpoint.rsplit(":", 1)[1])


def topology(
    names: list[str],
    config_dir: Path = NATIVE_CONFIG_DIR,
    zenoh_dir: Path = NATIVE_ZENOH_DIR,
    router_listen: str | None = NATIVE_ROUTER_LISTEN,
    state_root: Path | None = None,
) -> list[ProcessSpec]:
    """The native processes for these services, the router first unless ``router_listen`` is None; with
    ``state_root``, the services that keep state keep it there."""
    services = ([ROUTER] if router_listen else []) + [spec(n) for n in names if n != ROUTER.name]
    return [
        ProcessSpec(
            name=s.name,
            argv=tuple(native_command(s, config_dir, zenoh_dir)),
            env=(native_env(s, router_listen) if router_listen else {}) | (state_env(s, state_root) if state_root else {}),
            ready_port=port_of(router_listen) if s is ROUTER else None,
            stops_first=s.drives_clock,
        )
        for s in services
    ]
