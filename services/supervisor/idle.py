"""What the supervisor does while no waypoint is pending.

The camera sees only ahead, so "no valid waypoint" at one place and heading does not mean the mission is
done: first turn in place (look around), then drive the relocation graph to the nearest traversed place
that was never looked around from and look there, then lift the taboo regions that may shut off the
rest of the site and look again, and only then declare completion.
"""

from __future__ import annotations

from collections import Counter
from typing import Protocol

import numpy as np

from schemas.exploration import GoalKind
from schemas.geometry import wrap_angle
from services.supervisor.config import SupervisorConfig
from services.supervisor.goals import Point, as_tuple
from services.supervisor.mission import MissionState
from services.supervisor.policy import Event


class Host(Protocol):
    """What the idle behaviour needs of the supervisor it runs in."""

    config: SupervisorConfig
    counters: Counter

    def fire(self, event: Event) -> None: ...

    def send(self, position: Point, kind: GoalKind, yaw: float | None = None) -> None: ...

    def send_next_node(self) -> None: ...

    def cancel_active(self) -> None: ...

    def drop_failed_leg(self) -> None: ...


class IdleBehaviour:
    def __init__(self, mission: MissionState, host: Host):
        self.mission = mission
        self.host = host

    def when_idle(self, idle: float) -> None:
        """No waypoint pending for ``idle`` s: look around, revisit places not looked around from, complete."""
        m, cfg = self.mission, self.host.config
        if m.looks < cfg.look_around_turns and m.heading is not None:
            if idle >= cfg.look_around_after_s:
                self.host.fire(Event.LOOK)
            return
        if cfg.revisit_spacing > 0 and idle >= cfg.look_around_after_s and m.robot is not None:
            m.relocation_path = [as_tuple(p) for p in m.graph.path_to_unlooked(
                m.robot, np.asarray(m.looked).reshape(-1, 3), cfg.revisit_spacing)]
            if m.relocation_path:
                self.host.fire(Event.REVISIT)
                return
        if idle >= cfg.completion_idle_s:
            lift = cfg.taboo_lift_before_complete and m.taboo.liftable()
            self.host.fire(Event.TABOO_STANDS if lift else Event.IDLE_TIMEOUT)

    def send_look(self) -> None:
        m = self.mission
        step = 2 * np.pi / (self.host.config.look_around_turns + 1)
        self.host.send(as_tuple(m.robot), "look", yaw=float(wrap_angle(m.heading + step)))

    def end_look(self) -> None:
        m = self.mission
        m.looks += 1
        m.active = None
        if m.looks == self.host.config.look_around_turns:
            m.looked.append(as_tuple(m.robot))

    def abort_look(self) -> None:
        self.host.cancel_active()
        self.end_look()

    def start_revisit(self) -> None:
        self.host.counters["revisits"] += 1
        self.host.send_next_node()

    def end_revisit(self) -> None:
        """Here the look around starts again. The revisited place counts as looked around from even
        when it was not reached, so an unreachable place is not retried for ever."""
        m = self.mission
        m.looked.append(m.relocation_path[-1] if m.relocation_path else m.active.position)
        m.active, m.relocation_path = None, []

    def fail_revisit(self) -> None:
        self.host.drop_failed_leg()
        self.end_revisit()

    def abort_revisit(self) -> None:
        self.host.cancel_active()
        self.fail_revisit()

    def declare_complete(self) -> None:
        m = self.mission
        idle_s = self.host.config.completion_idle_s
        m.reason = f"no valid waypoint for {idle_s:g} s, after looking around from {len(m.looked)} place(s)"
        if lifted := len(m.taboo.lifted):
            m.reason += f" and lifting {lifted} taboo region{'s' * (lifted > 1)}"
