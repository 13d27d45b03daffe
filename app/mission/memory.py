"""Run a whole mission in one process on the in-memory bus: virtual time, fast and repeatable."""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterable
from pathlib import Path

from app.mission.config import MissionConfig
from app.mission.monitor import MissionRecord, Monitor
from app.mission.variants import run_values
from app.services import SERVICES, mission_services
from schemas import Message
from schemas.keys import Topic
from sge.bus import Bus, MemoryHub
from sge.node import Node

log = logging.getLogger("sge.mission")


def run_in_memory(mission: MissionConfig, state_dir: Path | None = None,
                  listen: Iterable[tuple[Topic, Callable[[Message], None]]] = (),
                  observers: Iterable[Callable[[Bus], Node]] = ()) -> MissionRecord:
    """``state_dir`` None: services keep no state on disk (nothing restarts in one process, and a
    benchmark sweep should not spend its time on fsync). ``listen``: more subscribers (evaluations);
    ``observers``: nodes that only watch (a recorder), made on their own bus before the services."""
    mission = mission.model_copy(update={"lockstep": "off"})  # one process, one order: in step already
    hub = MemoryHub(mission.robot)
    monitor = Monitor(hub.bus())  # first, so that it hears what the services announce as they start
    if listen:
        tap = hub.bus()
        for topic, handler in listen:
            tap.subscribe(topic, handler)
    nodes = [make(hub.bus()) for make in observers]
    for name in mission_services(mission.planner):
        spec = SERVICES[name]
        values = {**run_values(mission, spec, state_dir, stepped=True), **spec.virtual_time}
        nodes.append(spec.node_class(hub.bus(), spec.config_class.load(None, **values)))
    sim = next(node for node in nodes if node.name in SERVICES and SERVICES[node.name].drives_clock)
    # until the simulator's own budget is spent, as over Zenoh: the step at t = budget included
    hub.run(until=lambda: monitor.complete or sim.finished, max_time=mission.budget_s + 1.0)
    for node in nodes:
        node.close()
    hub.drain()
    log.info("%s on %s seed %d: %s after %.0f s sim", mission.label, mission.world, mission.seed,
             monitor.record.progress.state, monitor.record.sim_time)
    return monitor.record
