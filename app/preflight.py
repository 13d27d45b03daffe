"""What ``sge run`` and ``sge launch`` check before they start any process.

A mistyped world or an unreadable config file found by a service after every other one has started
costs a restart cycle and ends in a traceback; found here, it is one line on stderr and exit status 2.
Each check raises ``ValueError`` with that line; argument types raise argparse's error.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path
from typing import NoReturn

from app.services import EXTRAS, SERVICES, ServiceSpec
from sim_bridge.config import SimConfig

BAD_KEY_CHARS = set("/*$?# ")  # a Zenoh key chunk holds none of these


class Parser(argparse.ArgumentParser):
    """argparse, with a bad argument said in one line (the usage is one ``--help`` away)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


def positive(text: str) -> float:
    """An argument type: a finite number above zero."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a number above 0, got {text}")
    return value


def natural(text: str) -> int:
    """An argument type: a whole number, zero or more (seeds, counts)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be 0 or more, got {text}")
    return value


def key_chunk(text: str) -> str:
    """An argument type: one chunk of a key expression (a robot's name in ``sge/<robot>/...``)."""
    if not text or BAD_KEY_CHARS & set(text):
        raise argparse.ArgumentTypeError(f"{text!r}: a key chunk cannot be empty nor hold a space or any of /*$?#")
    return text


def service_names(text: str) -> list[str]:
    """An argument type: service names separated by commas, each one SGE runs (``sampler,planner``)."""
    names = [name.strip() for name in text.split(",") if name.strip()]
    if unknown := [name for name in names if name not in SERVICES and name not in EXTRAS]:
        raise argparse.ArgumentTypeError(f"no service {', '.join(unknown)} (known: {', '.join([*SERVICES, *EXTRAS])})")
    if not names:
        raise argparse.ArgumentTypeError("expected service names separated by commas")
    return names


def endpoint(text: str) -> str:
    """An argument type: a Zenoh endpoint with a port, ``tcp/127.0.0.1:7447``."""
    protocol, _, address = text.partition("/")
    _, _, port = address.rpartition(":")
    if not protocol or not port.isdigit() or not 0 < int(port) < 65536:
        raise argparse.ArgumentTypeError(f"expected <protocol>/<host>:<port>, got {text!r}")
    return text


def check_world(spec: str, what: str = "--world") -> None:
    """A world ``sim_bridge.worlds.load_world`` takes, checked without building it."""
    from sim_bridge.worlds import check_world  # here: the simulator's package loads trimesh

    try:
        check_world(spec)
    except ValueError as e:
        raise ValueError(f"{what}: {e}") from None


def check_writable(folder: Path, what: str = "--results") -> None:
    """The folder exists or can be made, and a file can be written in it."""
    try:
        if folder.exists() and not folder.is_dir():
            raise ValueError(f"{what} {folder}: a file, not a folder")
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as e:
        raise ValueError(f"{what} {folder}: cannot write there ({e.strerror})") from None


def check_configs(services: list[ServiceSpec], config_dir: Path) -> None:
    """Every service's ``<config_dir>/<name>.yaml`` loads and validates as the service will load it
    (``ConfigError`` names the file and line, or the key), and a world it names exists."""
    missing = [str(p) for s in services if not (p := config_dir / f"{s.name}.yaml").is_file()]
    if missing:
        raise ValueError(f"missing config file(s): {', '.join(missing)}")
    for s in services:
        path = config_dir / f"{s.name}.yaml"
        config = s.config_class.load(path)
        if isinstance(config, SimConfig):  # its world is built only once every service is up
            check_world(config.world, f"{path}: world")


def check_certificates(folder: Path, identities: list[str]) -> None:
    """The files of ``make certs`` a run with these identities needs, each readable."""
    names = ["ca.pem", "router-cert.pem", "router-key.pem"]
    names += [f"{i}-{part}.pem" for i in dict.fromkeys(identities) for part in ("cert", "key")]
    missing = [n for n in names if not (folder / n).is_file()]
    if missing:
        raise ValueError(f"--tls {folder}: no {', '.join(missing[:4])}{' ...' if len(missing) > 4 else ''} "
                         "(make certs writes them: bash deploy/certs.sh FOLDER)")


def check_router_config(path: Path, what: str) -> list[str]:
    """A Zenoh JSON5 file the router will read; its listen endpoints."""
    from sge.bus.session import listen_endpoints

    if not path.is_file():
        raise ValueError(f"{what} {path}: no such file")
    return listen_endpoints(path)
