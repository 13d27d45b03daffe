"""``sge record OUT.mcap`` and ``sge viz``: the recorder service in this process, joined to a running mission."""

from __future__ import annotations

import argparse
from pathlib import Path

from app import access, preflight
from app.launch_config import NATIVE_CONFIG_DIR, NATIVE_ROUTER_LISTEN, REPO
from services.recorder.config import RecorderConfig, VizConfig
from services.recorder.node import RecorderNode, VizNode
from sge.runtime import main as run_service


def common(p: argparse.ArgumentParser, service: str) -> None:
    p.add_argument("--keys", default="**", help="key expression under sge/<robot>/ (default: everything)")
    p.add_argument("--connect", type=preflight.endpoint, default=NATIVE_ROUTER_LISTEN,
                   help=f"the mission's Zenoh router (default {NATIVE_ROUTER_LISTEN}, sge launch's; sge run prints its own)")
    p.add_argument("--tls", type=Path, metavar="DIR", help=f"join over mutual TLS as {service} (make certs; --connect tls/…)")
    p.add_argument("--robot", type=preflight.key_chunk, default="robot")
    p.add_argument("--config", type=Path, default=REPO / NATIVE_CONFIG_DIR / f"{service}.yaml")
    p.add_argument("--max-seconds", type=preflight.positive, help="stop after this many seconds")


def service_argv(args: argparse.Namespace) -> list[str]:
    return ["--config", str(args.config)] + (["--max-seconds", str(args.max_seconds)] if args.max_seconds else [])


def bus_values(args: argparse.Namespace, service: str) -> dict:
    zenoh = access.client_settings(service, args.tls, args.connect).model_dump(mode="json") if args.tls \
        else {"connect": [args.connect]}
    return {"robot": args.robot, "keys": args.keys, "zenoh": zenoh}


def record(argv: list[str]) -> int:
    p = preflight.Parser(prog="sge record", description="record every message of a mission into MCAP")
    p.add_argument("output", type=Path, help="the MCAP file to write (never over one that exists)")
    p.add_argument("--no-foxglove", action="store_true", help="only SGE's own channels, no Foxglove views")
    p.add_argument("--live-port", type=int, help="also serve the live view on this port")
    common(p, "recorder")
    args = p.parse_args(argv)
    values = bus_values(args, "recorder") | {"output": args.output, "foxglove": not args.no_foxglove, "live_port": args.live_port}
    return run_service("recorder", RecorderConfig, RecorderNode, service_argv(args), values)


def viz(argv: list[str]) -> int:
    p = preflight.Parser(prog="sge viz", description="serve a mission live to the Foxglove app (WebSocket)")
    p.add_argument("--port", type=int, default=8765, help="WebSocket port (Foxglove's default 8765; 0: any)")
    p.add_argument("--host", default="127.0.0.1", help="address to serve on (0.0.0.0: every interface)")
    common(p, "viz")
    args = p.parse_args(argv)
    values = bus_values(args, "viz") | {"live_port": args.port, "live_host": args.host}
    return run_service("viz", VizConfig, VizNode, service_argv(args), values)
