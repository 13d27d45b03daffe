"""Is a service alive? Exit 0 when its liveliness token is on the bus, 1 when not (a compose health check).

``python -m sge.health odometry --config deploy/config/odometry.yaml`` reads the service's robot name
and Zenoh settings the way the service does (YAML, then ``SGE_ODOMETRY_...``) and joins as a client of
the endpoints it connects to. ``python -m sge.health router --connect tcp/127.0.0.1:7447`` checks that
a router answers there.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pydantic_settings import SettingsConfigDict

from schemas.keys import HEALTH
from sge.bus.session import TransportError, open_session
from sge.settings import ServiceSettings, ZenohSettings, service_config


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge-health", description="exit 0 when the service's liveliness token is present")
    p.add_argument("service", help="service name, or 'router'")
    p.add_argument("--config", type=Path, help="the service's YAML config")
    p.add_argument("--connect", action="append", default=[], help="endpoint to join through, repeatable")
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for the answer")
    return p.parse_args(argv)


def service_settings(service: str, path: Path | None) -> ServiceSettings:
    """The shared part of a service's configuration; its own keys are ignored here."""

    class Shared(ServiceSettings):
        model_config = SettingsConfigDict(**{**service_config(service), "extra": "ignore"})

    return Shared.load(path)


def as_client(settings: ZenohSettings, connect: list[str]) -> ZenohSettings:
    connect = connect or settings.connect
    if not connect:
        return settings.model_copy(update={"shared_memory": False})
    return settings.model_copy(update={"mode": "client", "connect": connect, "listen": [], "shared_memory": False})


def router_answers(connect: list[str], timeout: float) -> bool:
    session = open_session(ZenohSettings(mode="client", connect=connect or ["tcp/127.0.0.1:7447"], shared_memory=False))
    try:
        return bool(list(session.info.routers_zid()))
    finally:
        session.close()


def service_alive(service: str, config: ServiceSettings, connect: list[str], timeout: float) -> bool:
    session = open_session(as_client(config.zenoh, connect))
    try:
        key = HEALTH.format(robot=config.robot, service=service)
        return any(r.ok is not None for r in session.liveliness().get(key, timeout=timeout))
    finally:
        session.close()


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        if args.service == "router":
            ok = router_answers(args.connect, args.timeout)
            where = "router"
        else:
            config = service_settings(args.service, args.config)
            ok = service_alive(args.service, config, args.connect, args.timeout)
            where = HEALTH.format(robot=config.robot, service=args.service)
    except (OSError, ValueError, TransportError) as e:
        print(f"{args.service}: unhealthy: {e}", file=sys.stderr)
        return 1
    print(f"{args.service}: {'alive' if ok else 'no answer'} ({where})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
