"""Run a whole mission in one process on the in-memory bus: virtual time, fast and repeatable."""

from __future__ import annotations

import importlib
import inspect
import logging
from pathlib import Path

from sge.bus import MemoryHub
from sge.mission.config import MissionConfig
from sge.mission.monitor import MissionRecord, Monitor
from sge.mission.variants import run_values, services
from sge.node import Node
from sge.services import SERVICES
from sge.settings import ServiceSettings

log = logging.getLogger("sge.mission")

# One first solution, then the seeded compiled polish: same input, same route, ~20 ms at 50 nodes,
# as good as a 50 ms Guided Local Search on random instances (bench/planner.py measures both).
DETERMINISTIC_SOLVER = {"solution_limit": 1, "first_solution": "PATH_CHEAPEST_ARC"}


def service_classes(module: str) -> tuple[type[ServiceSettings], type[Node]]:
    """The config and node classes a service package defines in its config.py and node.py."""

    def defined(mod, base):
        found = [c for _, c in inspect.getmembers(mod, inspect.isclass) if issubclass(c, base) and c.__module__ == mod.__name__]
        if len(found) != 1:
            raise LookupError(f"{mod.__name__}: expected one {base.__name__} subclass, found {len(found)}")
        return found[0]

    config = importlib.import_module(f"{module}.config")
    node = importlib.import_module(f"{module}.node")
    return defined(config, ServiceSettings), defined(node, Node)


def run_in_memory(mission: MissionConfig, state_dir: Path | None = None) -> MissionRecord:
    """``state_dir`` None: services keep no state on disk (nothing restarts in one process, and a
    benchmark sweep should not spend its time on fsync)."""
    hub = MemoryHub(mission.robot)
    nodes = []
    for name in services(mission):
        config_cls, node_cls = service_classes(SERVICES[name].module)
        keeps_state = "state_dir" in config_cls.model_fields
        values = run_values(mission, name, keeps_state and state_dir is not None, Path(state_dir or "."))
        if keeps_state and state_dir is None:
            values["state_dir"] = None
        if name == "planner":  # virtual time: a wall-clock solver budget would make runs differ
            values = {**DETERMINISTIC_SOLVER, **values}
        if name == "sim_bridge":
            values["real_time_factor"] = 1.0  # virtual time: bus time is sim time
        nodes.append(node_cls(hub.bus(), config_cls.load(None, **values)))
    monitor = Monitor(hub.bus())
    hub.run(until=lambda: monitor.complete, max_time=mission.budget_s)
    for node in nodes:
        node.close()
    hub.drain()
    log.info("%s on %s seed %d: %s after %.0f s sim", mission.label, mission.world, mission.seed,
             monitor.record.progress.state, monitor.record.sim_time)
    return monitor.record
