"""Who may publish what: the router's default-deny access control, built from the key registry.

Each identity is a certificate ``CN=sge-<name>`` (``make certs``). Every identity may subscribe to and
query SGE's topics and receives what the router forwards; each may put only its own keys. Only the
supervisor (or the frontier baseline that replaces it) puts goals, only segmentation puts labels, only
the simulator or a robot bridge puts sensors, only ``operator`` puts configuration updates. A
connection whose certificate names no identity here may do nothing.

``sge acl [--out FILE] [--tls-dir DIR] [--listen EP ...] [--ros2-domain N]`` writes the router's Zenoh
config; ``deploy/zenoh/router-secure.json5`` is its output with the defaults (a test keeps them equal).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from app.services import EXTRAS, ROUTER, SERVICES
from schemas import keys as k
from schemas.keys import TOPICS, Topic
from sge.settings import TlsSettings, ZenohSettings

SENSORS = ("sim_bridge", "ros2_bridge")  # the simulator, or a real robot through its bridge
PUBLISHERS: dict[Topic, tuple[str, ...]] = {
    k.RGB: SENSORS, k.DEPTH: SENSORS, k.CAMERA_INFO: SENSORS, k.LIDAR: SENSORS, k.WHEEL_ODOM: SENSORS,
    k.NAV_STATUS: SENSORS,
    k.LABELS_GT: ("sim_bridge",), k.POSE_GT: ("sim_bridge",), k.CLOCK: ("sim_bridge",), k.METRICS: ("sim_bridge",),
    k.LABELS: ("segmentation",),
    k.ODOM: ("odometry", "ros2_bridge"), k.REGISTERED_SCAN: ("odometry", "ros2_bridge"),
    k.SAMPLER_DEBUG: ("sampler",), k.CANDIDATES: ("sampler",), k.HAZARDS: ("sampler",),
    k.WAYPOINTS: ("validator",), k.REVOKED: ("validator",),
    k.PLAN: ("planner",),
    k.NAV_GOAL: ("supervisor", "frontier"), k.PROGRESS: ("supervisor", "frontier"),
    k.WAYPOINT_EVENTS: ("supervisor",), k.TABOO: ("supervisor",), k.EXPLORED: ("supervisor",),
    k.RELOCATION_GRAPH: ("supervisor",),
    k.ODOM_RESET: ("operator",), k.CONFIG: ("operator",),
}
OWN = (k.DIAGNOSTICS, k.SYNC, k.DELIVER)  # per-service keys: each service puts or answers its own
OPERATOR, ROS2_ROBOT = "operator", "ros2_robot"  # a person's tools; a ROS 2 robot's rmw_zenoh router or nodes
ROS2_SIDE = ("ros2_bridge", ROS2_ROBOT)

SERVICE_NAMES = tuple(n for n in [*SERVICES, *EXTRAS] if n != ROUTER.name)
IDENTITIES = (*SERVICE_NAMES, OPERATOR, ROS2_ROBOT)

ALL_MESSAGES = ["put", "delete", "declare_subscriber", "query", "reply", "declare_queryable",
                "liveliness_token", "liveliness_query", "declare_liveliness_subscriber"]
OWN_MESSAGES = ["put", "declare_queryable", "reply", "liveliness_token"]
READ_MESSAGES = ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query"]

TLS_DIR = "/etc/sge/tls"
LISTEN = ["tls/0.0.0.0:7448", "tcp/127.0.0.1:7447"]  # TLS for every session; plain TCP on loopback only


def common_name(identity: str) -> str:
    return f"sge-{identity}"


def own_keys(identity: str) -> list[str]:
    """The key expressions this identity may put, declare a queryable on, or answer."""
    out = [t.key("*") for t, who in PUBLISHERS.items() if identity in who]  # a per-service key: any service's
    if identity in SERVICE_NAMES:
        out += [t.key("*", identity) for t in OWN]
    out += [cache(key) for key in out]  # a lock-stepped publisher's cache (sge.bus.session) answers there
    if identity in SERVICE_NAMES:
        out.append(k.HEALTH.format(robot="*", service=identity))
    return out


def cache(key: str) -> str:
    """Where zenoh-ext's advanced publishers on ``key`` keep their last samples (and say they are there),
    and where a subscriber that starts late asks for them."""
    return f"{key}/@adv/**"


def rules(ros2_domain: int) -> list[dict]:
    readable = [t.key("*") for t in TOPICS if not t.per_service]
    caches = [cache(key) for key in readable]  # a restarted subscriber finds the publishers' caches and asks them
    ros2 = [f"{ros2_domain}/**", f"@ros2_lv/{ros2_domain}/**"]
    out = [
        _rule("receive", ALL_MESSAGES, ["**", cache("**")], flow="egress"),  # what the router forwards to anyone who may join
        _rule("read", READ_MESSAGES, ["sge/**", *caches]),
        _rule("query", ["query"], readable + caches),
        _rule("lockstep", ["query"], [k.SYNC.key("*", "*"), k.DELIVER.key("*", "*")]),  # the simulator's clock
        _rule("ros2", ALL_MESSAGES, ros2),
    ]
    return out + [_rule(f"{name} publishes", OWN_MESSAGES, keys) for name in IDENTITIES if (keys := own_keys(name))]


def _rule(rule_id: str, messages: list[str], key_exprs: list[str], flow: str = "ingress") -> dict:
    return {"id": rule_id, "permission": "allow", "flows": [flow], "messages": messages, "key_exprs": key_exprs}


def policies() -> list[dict]:
    out = []
    for name in IDENTITIES:
        granted = ["receive", "read", "query"] + (["lockstep"] if name == "sim_bridge" else [])
        granted += ["ros2"] if name in ROS2_SIDE else []
        granted += [f"{name} publishes"] if own_keys(name) else []
        out.append({"id": name, "rules": granted, "subjects": [name]})
    return out


def access_control(ros2_domain: int = 0) -> dict:
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules(ros2_domain),
        "subjects": [{"id": name, "cert_common_names": [common_name(name)]} for name in IDENTITIES],
        "policies": policies(),
    }


def router_config(tls_dir: str = TLS_DIR, listen: list[str] | None = None, ros2_domain: int = 0) -> dict:
    """The router's Zenoh config: mutual TLS with the CA of ``make certs``, and the access control."""
    return {
        "mode": "router",
        "listen": {"endpoints": listen or LISTEN},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": {
            "root_ca_certificate": f"{tls_dir}/ca.pem",
            "listen_certificate": f"{tls_dir}/router-cert.pem",
            "listen_private_key": f"{tls_dir}/router-key.pem",
            "enable_mtls": True,
        }}},
        "access_control": access_control(ros2_domain),
    }


def client_settings(identity: str, tls_dir: Path, endpoint: str) -> ZenohSettings:
    """A client of the router at ``endpoint`` (``tls/host:port``) with this identity's certificate."""
    return ZenohSettings(mode="client", connect=[endpoint], listen=[], tls=TlsSettings(
        root_ca_certificate=tls_dir / "ca.pem", certificate=tls_dir / f"{identity}-cert.pem",
        private_key=tls_dir / f"{identity}-key.pem", enable_mtls=True))


HEADER = """\
// The robot's router with mutual TLS and default-deny access control: written by `sge acl` from
// app/access.py (do not edit by hand; `sge acl --help`). Certificates from `make certs`, mounted at
// /etc/sge/tls. Every session is TLS with a certificate of the CA; plain TCP listens on loopback only
// (health checks: a session there has no identity and may do nothing). deploy/README.md explains it.
"""


def render(config: dict) -> str:
    text = json.dumps(config, indent=2)
    # A list of names on one line: the policy reads as a table.
    text = re.sub(r"\[\s+([^\[\]{}]*?)\s+\]", lambda m: "[" + re.sub(r",\s+", ", ", m[1]) + "]", text)
    return HEADER + text + "\n"


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge acl", description="write the router's mutual-TLS, default-deny Zenoh config")
    p.add_argument("--out", type=Path, help="file to write (default: standard output)")
    p.add_argument("--tls-dir", default=TLS_DIR, help=f"where the router finds ca.pem and router-*.pem ({TLS_DIR})")
    p.add_argument("--listen", action="append", help=f"listen endpoint, repeatable (default {' '.join(LISTEN)})")
    p.add_argument("--ros2-domain", type=int, default=0, help="the ROS 2 robot's ROS_DOMAIN_ID (0)")
    return p.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    text = render(router_config(args.tls_dir, args.listen, args.ros2_domain))
    if args.out:
        args.out.write_text(text)
        print(f"sge acl: wrote {args.out} ({len(IDENTITIES)} identities)", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
