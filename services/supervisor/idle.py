"""What the supervisor does while no waypoint is pending (a mixin of ``Supervisor``, whose state it uses).

The camera sees only ahead, so "no valid waypoint" at one place and heading does not mean the mission is
done: first turn in place (look around), then drive the relocation graph to the nearest traversed place
that was never looked around from and look there, and only then declare completion.
"""

from __future__ import annotations

import numpy as np

from services.supervisor.goals import as_tuple
from services.supervisor.policy import Event


class IdleBehaviour:
    def _when_idle(self, idle: float) -> None:
        """No pending waypoint: look around, then revisit places not looked around from, then complete."""
        cfg = self.config
        if self.looks < cfg.look_around_turns and self.heading is not None:
            if idle >= cfg.look_around_after_s:
                self.fire(Event.LOOK)
            return
        if cfg.revisit_spacing > 0 and idle >= cfg.look_around_after_s and self.robot is not None:
            self.relocation_path = [as_tuple(p) for p in self.graph.path_to_unlooked(
                self.robot, np.asarray(self.looked).reshape(-1, 3), cfg.revisit_spacing)]
            if self.relocation_path:
                self.fire(Event.REVISIT)
                return
        if idle >= cfg.completion_idle_s:
            self.fire(Event.IDLE_TIMEOUT)

    def _send_look(self) -> None:
        step = 2 * np.pi / (self.config.look_around_turns + 1)
        self._send(as_tuple(self.robot), "look", yaw=float(np.angle(np.exp(1j * (self.heading + step)))))

    def _end_look(self) -> None:
        self.looks += 1
        self.active = None
        if self.looks == self.config.look_around_turns:
            self.looked.append(as_tuple(self.robot))

    def _start_revisit(self) -> None:
        self.counters["revisits"] += 1
        self._send_next_node()

    def _end_revisit(self) -> None:
        """Here the look around starts again. The revisited place counts as looked around from even
        when it was not reached, so an unreachable place is not retried for ever."""
        self.looked.append(self.relocation_path[-1] if self.relocation_path else self.active.position)
        self.active, self.relocation_path = None, []

    def _fail_revisit(self) -> None:
        self._drop_failed_leg()
        self._end_revisit()

    def _abort_revisit(self) -> None:
        self.out.goals.append(self.active_goal_message(cancel=True))
        self._fail_revisit()

    def _abort_look(self) -> None:
        self.out.goals.append(self.active_goal_message(cancel=True))
        self._end_look()
