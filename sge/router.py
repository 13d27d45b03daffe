"""A Zenoh router as a Python session: what clients behind it (compose services, the GPU box) connect to.

``python -m sge.router --config deploy/zenoh/router.json5 [--listen tcp/127.0.0.1:7447] [--max-seconds N]``.
Listen endpoints come from the file, then ``SGE_ROUTER_LISTEN`` (a JSON list), then ``--listen``.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
from pathlib import Path

from sge.bus.session import TransportError, open_session, zenoh_config
from sge.runtime import StopRequest
from sge.settings import ZenohSettings
from sge.zenoh_log import ZenohLog

log = logging.getLogger("sge.router")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge-router", description="Zenoh router for SGE services")
    p.add_argument("--config", type=Path, help="zenoh JSON5 file (deploy/zenoh/router.json5)")
    p.add_argument("--listen", action="append", default=[], help="listen endpoint, repeatable; overrides the file")
    p.add_argument("--max-seconds", type=float, help="stop after this many seconds")
    return p.parse_args(argv)


def listen_endpoints(args: argparse.Namespace) -> list[str]:
    if args.listen:
        return args.listen
    from_env = os.environ.get("SGE_ROUTER_LISTEN")
    if from_env:
        endpoints = json.loads(from_env)
        if not isinstance(endpoints, list) or not all(isinstance(e, str) for e in endpoints):
            raise ValueError(f"SGE_ROUTER_LISTEN must be a JSON list of endpoints, got {from_env!r}")
        return endpoints
    return []


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level="INFO", format="%(asctime)s %(levelname)s %(name)s: %(message)s", datefmt="%H:%M:%S")
    args = parse_args(argv)
    zenoh_log = ZenohLog()
    stop = StopRequest("router")  # before the session: a stop while it opens is a stop, not a kill
    try:
        settings = ZenohSettings(mode="router", config_file=args.config, listen=listen_endpoints(args))
        access_control = json.loads(zenoh_config(settings).get_json("access_control/enabled"))
        zenoh_log.start(access_control)
        session = open_session(settings)
    except (ValueError, TransportError) as e:
        print(f"sge-router: cannot start: {e}", file=sys.stderr)
        return 2
    log.info("router %s listening on %s%s", session.info.zid(), settings.listen or "the file's endpoints",
             ", access control on (refusals logged)" if access_control else "")
    try:
        stop.wait(args.max_seconds)
    finally:
        session.close()
    log.info("router stopped; %s", zenoh_log.summary())
    return 0


if __name__ == "__main__":
    sys.exit(main())
