from schemas import HazardPoints, NavGoal
from schemas.keys import HAZARDS, METRICS, NAV_GOAL
from sge.bus import Bus
from sge.node import Node
from sim_bridge.config import SimConfig
from sim_bridge.sim import Simulator
from sim_bridge.world import World


class SimNode(Node):
    """Steps the simulator on a bus timer (period dt / real_time_factor) and publishes what it returns."""

    name = "sim_bridge"

    def __init__(self, bus: Bus, config: SimConfig, world: World | None = None):
        super().__init__(bus, config)
        self.sim = Simulator(config, world)
        self.finished = False
        bus.subscribe(NAV_GOAL, self.on_goal)
        bus.subscribe(HAZARDS, self.on_hazards)
        bus.serve(METRICS, self.sim.snapshot)
        bus.timer(config.physics_dt / config.real_time_factor, self.tick)
        self.log.info("world %s (seed %d), spawn %s", self.sim.world.name, config.seed, self.sim.world.spawn)

    def reconfigure(self, config: SimConfig) -> None:
        pending = self.sim.reconfigure(config)
        if pending:
            self.counters["config_needs_restart"] += 1
            self.log.warning("configuration of %s applies at the next start only", ", ".join(pending))

    def on_goal(self, goal: NavGoal) -> None:
        self._publish(self.sim.on_goal(goal))

    def on_hazards(self, msg: HazardPoints) -> None:
        self.counters["hazard_points"] += len(msg.points)
        self.sim.on_hazards(msg)

    def tick(self) -> None:
        if self.finished:
            return
        with self.timings.stage("step"):
            out = self.sim.step()
        self._publish(out)
        if self.sim.finished:
            self.finished = True
            self.log.info("max_sim_time %.1f s reached; results in %s", self.sim.time, self.config.results_dir)

    def _publish(self, out) -> None:
        for topic, msg in out:
            self.bus.publish(topic, msg)

    def finish(self):
        """Write metrics.json and trajectory.csv now (also done periodically, at max_sim_time and on close)."""
        return self.sim.write_results()

    def close(self) -> None:
        self.finish()
