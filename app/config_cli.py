"""``sge config SERVICE KEY=VALUE ...``: change a running service's configuration (a ConfigUpdate).

Keys are dotted paths into the service's config (``boundary.box``), values YAML (``[0, 0, -1, 9, 9, 3]``,
``true``, ``2.5``). The service validates the update and keeps its old config if it is refused. Under
the router's access control only the ``operator`` identity may send one: ``--tls deploy/tls`` joins
with ``operator-cert.pem``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import yaml

from app import access, preflight
from schemas.keys import CONFIG
from schemas.system import ConfigUpdate
from sge.bus.session import TransportError, ZenohBus
from sge.settings import ZenohSettings, deep_merge

LINGER_S = 0.5  # the update on its way before the session closes


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = preflight.Parser(prog="sge config", description=__doc__.splitlines()[0])
    p.add_argument("service", choices=sorted(access.SERVICE_NAMES))
    p.add_argument("values", nargs="+", metavar="KEY=VALUE", type=assignment)
    p.add_argument("--robot", type=preflight.key_chunk, default="robot")
    p.add_argument("--connect", type=preflight.endpoint, default="tcp/127.0.0.1:7447", help="the router (tcp/ or tls/)")
    p.add_argument("--tls", type=Path, metavar="DIR", help="join over mutual TLS as operator (make certs)")
    p.add_argument("--timeout", type=preflight.positive, default=5.0, help="seconds to wait for the service")
    return p.parse_args(argv)


def assignment(text: str) -> dict:
    key, sep, value = text.partition("=")
    if not sep or not key or any(not part for part in key.split(".")):
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE (KEY a dotted path), got {text!r}")
    try:
        out: dict = {key.split(".")[-1]: yaml.safe_load(value)}
    except yaml.YAMLError as e:
        raise argparse.ArgumentTypeError(f"{text!r}: the value is not YAML ({e.problem})") from None
    for part in reversed(key.split(".")[:-1]):
        out = {part: out}
    return out


def merged(values: list[dict]) -> dict:
    out: dict = {}
    for value in values:
        out = deep_merge(out, value)
    return out


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    settings = access.client_settings(access.OPERATOR, args.tls, args.connect) if args.tls else \
        ZenohSettings(mode="client", connect=[args.connect], listen=[])
    try:
        bus = ZenohBus(args.robot, settings.model_copy(update={"shared_memory": False}))
    except TransportError as e:
        print(f"sge config: cannot join {args.connect}: {e}", file=sys.stderr)
        return 2
    try:
        deadline = time.monotonic() + args.timeout
        while args.service not in bus.alive(timeout=0.5):
            if time.monotonic() > deadline:
                print(f"sge config: {args.service} is not on the bus of robot {args.robot!r} at {args.connect}",
                      file=sys.stderr)
                return 1
        update = ConfigUpdate(service=args.service, values=merged(args.values))
        bus.publish(CONFIG, update, service=args.service)
        bus.spin(lambda: False, max_seconds=LINGER_S)
    finally:
        bus.close()
    print(f"sge config: sent {update.values} to {args.service} (its log says whether it took them)", file=sys.stderr)
    return 0
