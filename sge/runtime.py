"""How every service starts: config, logging, bus, liveliness, diagnostics, signals, bounded modes."""

from __future__ import annotations

import argparse
import json
import logging
import signal
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from sge.bus import Bus
from sge.node import Node
from sge.settings import ServiceSettings

if TYPE_CHECKING:
    from sge.bus.session import ZenohBus

log = logging.getLogger("sge.runtime")
LINK_CHECK_S = 2.0  # how often a service checks that it still reaches its router; its first check too


class StopRequest(threading.Event):
    """Set by SIGTERM or SIGINT: the one stop flag of every long-running entry point."""

    def __init__(self, owner: str):
        super().__init__()
        self.owner = owner
        self.signal_name = ""
        for sig in (signal.SIGTERM, signal.SIGINT):
            signal.signal(sig, self._on_signal)

    def _on_signal(self, signum, _frame) -> None:
        self.signal_name = signal.Signals(signum).name
        log.info("%s: %s received, stopping", self.owner, self.signal_name)
        self.set()


class _JsonFormatter(logging.Formatter):
    def format(self, record: logging.LogRecord) -> str:
        return json.dumps(
            {"t": round(record.created, 3), "level": record.levelname, "logger": record.name, "msg": record.getMessage()}
        )


def setup_logging(level: str, fmt: str) -> None:
    handler = logging.StreamHandler(sys.stderr)
    if fmt == "json":
        handler.setFormatter(_JsonFormatter())
    else:
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s", "%H:%M:%S"))
    logging.basicConfig(level=level.upper(), handlers=[handler], force=True)


def parse_args(service: str, argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog=f"sge-{service}", description=f"SGE {service} service")
    p.add_argument("--config", type=Path, help=f"YAML file; SGE_{service.upper()}_... environment variables override it")
    p.add_argument("--dump-config", action="store_true", help="print the effective configuration as YAML and exit")
    p.add_argument("--max-seconds", type=float, help="stop after this many seconds")
    p.add_argument("--max-messages", type=int, help="stop after receiving this many messages")
    p.add_argument("--log-format", choices=["text", "json"], default="text")
    return p.parse_args(argv)


class RouterLink:
    """Says once that a service cannot reach what it connects to (a peer's Zenoh keeps trying), and
    once that it can again: otherwise a service started before its router waits without a word."""

    def __init__(self, bus: ZenohBus, service: str, endpoints: list[str]):
        self.bus, self.service, self.endpoints = bus, service, ", ".join(endpoints)
        self.linked = True  # nothing is said while the first check finds the link up

    def check(self) -> None:
        linked = self.bus.linked()
        if linked and not self.linked:
            log.info("%s reached %s", self.service, self.endpoints)
        elif not linked and self.linked:
            log.warning("%s cannot reach %s (is the router up?); Zenoh keeps trying", self.service, self.endpoints)
        self.linked = linked


def _received(bus: Bus) -> int:
    return sum(v for k, v in bus.counters.items() if k.startswith("received.") and ".config" not in k)


def main(
    service: str,
    config_cls: type[ServiceSettings],
    node_cls: Callable[[Bus, ServiceSettings], Node],
    argv: list[str] | None = None,
    overrides: dict | None = None,
) -> int:
    """Run a service until stopped; ``overrides``: values over its YAML and environment (a CLI's options)."""
    args = parse_args(service, argv)
    try:
        config = config_cls.load(args.config, **(overrides or {}))
    except (OSError, ValueError) as e:
        print(f"sge-{service}: invalid configuration: {e}", file=sys.stderr)
        return 2
    if args.dump_config:
        print(config.to_yaml(), end="")
        return 0
    setup_logging(config.log_level, args.log_format)

    # Here, so that importing the runtime loads no transport.
    from sge.bus.session import TransportError, ZenohBus

    stop = StopRequest(service)
    try:
        bus = ZenohBus(config.robot, config.zenoh)
    except TransportError as e:  # a malformed endpoint, or a client whose router is not there
        print(f"sge-{service}: cannot start: Zenoh: {e}", file=sys.stderr)
        return 2
    try:
        try:
            node = node_cls(bus, config)
        except (OSError, ValueError) as e:  # a file the config names is missing or wrong: say so, no traceback
            print(f"sge-{service}: cannot start: {e}", file=sys.stderr)
            return 2
        bus.declare_alive(service)
        bus.timer(config.diagnostics_period_s, node.publish_diagnostics)
        if config.zenoh.connect:
            bus.timer(LINK_CHECK_S, RouterLink(bus, service, config.zenoh.connect).check)
        log.info("%s started (robot %s, zenoh %s)", service, config.robot, config.zenoh.mode)
        started = time.monotonic()

        def should_stop() -> bool:
            return stop.is_set() or (args.max_messages is not None and _received(bus) >= args.max_messages)

        bus.spin(should_stop, args.max_seconds)
        node.publish_diagnostics()
        node.close()
        log.info("%s stopped after %.1f s, counters %s", service, time.monotonic() - started, dict(bus.counters))
        if timings := node.timings.summary():
            log.info("%s stage timings (ms, p50/p95 of the last %d): %s", service, node.timings.window,
                     ", ".join(f"{name} {t.p50_ms:.1f}/{t.p95_ms:.1f}" for name, t in sorted(timings.items())))
    finally:
        bus.close()
    return 0
