"""The service table: each process, its config and node classes, and what a mission gives it.

The launcher, ``sge run``, the in-memory runner and the compose check all read this table; nothing
looks a service up by reflection or special-cases its name.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from sge.node import Node
from sge.settings import ServiceSettings

SGE_PLANNERS = ("sge", "sge_uniform")
GEOMETRIC_PLANNERS = ("frontier", "nbv")  # baselines: the frontier service, by its strategy
ALL_PLANNERS = (*SGE_PLANNERS, *GEOMETRIC_PLANNERS)


def _load(ref: str) -> type:
    """``"package.module:Class"``, imported when first asked for (the launcher needs no service code)."""
    module, _, name = ref.partition(":")
    return getattr(importlib.import_module(module), name)


def _frozen(values: Mapping | None = None) -> Mapping:
    return MappingProxyType(dict(values or {}))


@dataclass(frozen=True)
class ServiceSpec:
    name: str
    module: str  # run as ``python -m <module>``
    config: str | None = None  # "module:Class" of its settings; None: the router, configured by a JSON5 file
    node: str | None = None  # "module:Class" of its node
    profile: str | None = None  # compose profile; None = core service
    planners: tuple[str, ...] = ()  # the mission planners it takes part in (``sge run --planner``)
    keeps_state: bool = False  # a mission gives it a state folder (``state_dir``) to resume from
    writes_results: bool = False  # a mission gives it a results folder (``results_dir``)
    drives_clock: bool = False  # the simulator: lock-stepped, it waits for the mission's other services
    stepped: Mapping = field(default_factory=_frozen)  # its values when the simulator steps the mission
    virtual_time: Mapping = field(default_factory=_frozen)  # and on the in-memory bus, over those
    in_container: Mapping = field(default_factory=_frozen)  # its environment in a container, beyond the bus's

    @property
    def config_class(self) -> type[ServiceSettings]:
        return _load(self.config)

    @property
    def node_class(self) -> type[Node]:
        return _load(self.node)


def _service(name: str, module: str, config: str, node: str, **kw) -> ServiceSpec:
    return ServiceSpec(name, module, f"{module}.config:{config}", f"{module}.node:{node}", **kw)


# A mission the simulator steps (on the in-memory bus, or lock-stepped over Zenoh) gives the planner
# a solve that depends on its input alone: one first solution and its seeded polish, not a search
# cut off by the wall clock; so both transports run the same mission. On the in-memory bus the
# simulator's bus time is sim time.
DETERMINISTIC_SOLVER = _frozen({"solution_limit": 1, "first_solution": "PATH_CHEAPEST_ARC"})

SERVICES: dict[str, ServiceSpec] = {
    s.name: s
    for s in (
        _service("sim_bridge", "sim_bridge", "SimConfig", "SimNode", profile="sim", planners=ALL_PLANNERS,
                 writes_results=True, drives_clock=True, keeps_state=True,
                 virtual_time=_frozen({"real_time_factor": 1.0})),
        _service("odometry", "services.odometry", "OdometryConfig", "OdometryNode", planners=ALL_PLANNERS),
        _service("segmentation", "services.segmentation", "SegmentationConfig", "SegmentationNode", planners=SGE_PLANNERS),
        _service("sampler", "services.sampler", "SamplerConfig", "SamplerNode", planners=SGE_PLANNERS, keeps_state=True),
        _service("validator", "services.validator", "ValidatorConfig", "ValidatorNode", planners=SGE_PLANNERS),
        _service("planner", "services.planner", "PlannerConfig", "PlannerNode", planners=SGE_PLANNERS,
                 keeps_state=True, stepped=DETERMINISTIC_SOLVER),
        _service("supervisor", "services.supervisor", "SupervisorConfig", "SupervisorNode", planners=SGE_PLANNERS,
                 keeps_state=True),
        # The geometric baselines replace sampler..supervisor.
        _service("frontier", "services.frontier", "FrontierConfig", "FrontierNode", profile="baseline",
                 planners=GEOMETRIC_PLANNERS),
    )  # fmt: skip
}

# Processes that are not mission services.
ROUTER = ServiceSpec("router", "sge.router")
MONITOR = ServiceSpec("monitor", "sge.monitor", "sge.monitor:MonitorConfig", "sge.monitor:MonitorNode", profile="viz")
# In a container the recorder writes a file per start on the results volume, and the live view listens
# on the container's interfaces (compose publishes its port on the host's loopback only).
RECORDER = _service("recorder", "services.recorder", "RecorderConfig", "RecorderNode", profile="record",
                    in_container=_frozen({"SGE_RECORDER_OUTPUT": "/var/lib/sge/results/recordings/"}))
VIZ = ServiceSpec("viz", "services.recorder.viz", "services.recorder.config:VizConfig",
                  "services.recorder.node:VizNode", profile="viz",  # the recorder's live view alone
                  in_container=_frozen({"SGE_VIZ_LIVE_HOST": "0.0.0.0"}))
# A ROS 2 robot's sensors in and goals out over rmw_zenoh, in place of the simulator (docs/ros2.md).
ROS2_BRIDGE = _service("ros2_bridge", "sim_bridge.ros2", "Ros2Config", "Ros2BridgeNode", profile="ros2")
EXTRAS: dict[str, ServiceSpec] = {s.name: s for s in (ROUTER, MONITOR, RECORDER, VIZ, ROS2_BRIDGE)}


def spec(name: str) -> ServiceSpec:
    return SERVICES.get(name) or EXTRAS[name]


def mission_services(planner: str) -> tuple[str, ...]:
    """The services a mission with this planner runs, in the table's order (the in-memory bus's too)."""
    return tuple(name for name, s in SERVICES.items() if planner in s.planners)
