"""The service topology: one table that the launcher, docker-compose.yml and the tests agree on."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ServiceSpec:
    name: str
    module: str  # run as ``python -m <module>``
    profile: str | None = None  # compose profile; None = core service


SERVICES: dict[str, ServiceSpec] = {
    s.name: s
    for s in (
        ServiceSpec("sim_bridge", "sim_bridge", profile="sim"),
        ServiceSpec("odometry", "services.odometry"),
        ServiceSpec("segmentation", "services.segmentation"),
        ServiceSpec("sampler", "services.sampler"),
        ServiceSpec("validator", "services.validator"),
        ServiceSpec("planner", "services.planner"),
        ServiceSpec("supervisor", "services.supervisor"),
        ServiceSpec("frontier", "services.frontier", profile="baseline"),  # replaces sampler..supervisor
    )
}
