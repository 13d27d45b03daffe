"""The lock-stepped simulator (settle order) on the in-memory bus: the clock waits for its services,
then for each step to settle; for a service that goes away it waits a while, then steps on without it. (The exact
order needs a transport between processes: tests/foundation/test_lockstep.py, tests/system/test_mission.py.)"""

from collections import Counter

from schemas import PointCloud
from schemas.keys import LIDAR
from sge.bus import MemoryHub
from sge.node import Node
from sge.settings import ServiceSettings
from sim_bridge.lockstep import Baseline
from sim_bridge.node import SimNode
from sim_bridge.worlds import make_world

from .conftest import sim_config


class Follower(Node):
    name = "follower"

    def __init__(self, bus):
        super().__init__(bus, ServiceSettings())
        self.stamps: list[float] = []
        bus.subscribe(LIDAR, self.on_scan)

    def on_scan(self, scan: PointCloud) -> None:
        self.stamps.append(scan.stamp)


def lockstepped(tmp_path, services=("follower",), restart_wait_s=30.0):
    hub = MemoryHub()
    config = sim_config(tmp_path, lockstep={"services": list(services), "order": "settle", "restart_wait_s": restart_wait_s},
                        lidar={"columns": 90})
    sim = SimNode(hub.bus(), config, make_world("box", 0, size=20.0))
    follower_bus = hub.bus()
    return hub, sim, Follower(follower_bus), follower_bus


def test_the_clock_starts_when_every_lockstepped_service_is_alive(tmp_path):
    hub, sim, follower, bus = lockstepped(tmp_path)
    hub.run(max_time=1.0)
    assert sim.sim.time == 0.0 and not follower.stamps and sim.counters["lockstep.waiting_to_start"] > 0
    bus.declare_alive("follower")
    hub.run(max_time=3.0)
    assert sim.started and follower.stamps[0] == 0.2 and sim.sim.time > 1.5
    assert sim.counters["lockstep.rounds"] >= sim.sim.steps  # at least one query a step


def test_the_clock_waits_for_a_service_that_vanished_then_steps_on_without_it(tmp_path):
    hub, sim, follower, bus = lockstepped(tmp_path, restart_wait_s=3.0)
    bus.declare_alive("follower")
    hub.run(max_time=1.0)
    bus.close()
    before = sim.sim.time
    hub.run(max_time=3.5)
    assert sim.sim.time == before and sim.counters["lockstep.waiting_for_restart"] > 0
    hub.run(max_time=6.0)
    assert sim.sim.time > before and sim.counters["lockstep.gave_up_waiting.follower"] == 1
    assert sim.counters["lockstep.no_answer.follower"] > 0


def test_a_restart_costs_wall_time_not_mission_time(tmp_path):
    hub, sim, follower, bus = lockstepped(tmp_path)
    bus.declare_alive("follower")
    hub.run(max_time=1.0)
    bus.close()
    before = sim.sim.time
    hub.run(max_time=5.0)
    assert sim.sim.time == before  # killed: the clock holds
    again = hub.bus()
    restarted = Follower(again)
    again.declare_alive("follower")
    hub.run(max_time=7.0)
    assert sim.sim.time > before and restarted.stamps[0] > before
    assert "lockstep.gave_up_waiting.follower" not in sim.counters


def test_lockstep_changes_nothing_on_the_memory_bus(tmp_path):
    """Every message is handled before the next timer there anyway: same scans, same trajectory."""
    runs = []
    for services in ((), ("follower",)):
        hub, sim, follower, bus = lockstepped(tmp_path / str(len(services)), services)
        bus.declare_alive("follower")
        hub.run(max_time=3.0)
        runs.append((follower.stamps, sim.sim.metrics.trajectory))
    assert runs[0] == runs[1] and runs[0][0]


def test_a_step_settles_only_when_every_message_sent_has_been_taken(tmp_path):
    """A message still on its way (sent by one service, not yet taken by another) keeps the step open."""
    from schemas import SyncReply

    hub, sim, follower, bus = lockstepped(tmp_path, services=("a", "b"))
    sim.started, sim._baseline = True, Baseline({("b", "sampler/candidates"): 0}, Counter())
    answers = iter([
        [SyncReply(service="a", sent={"sampler/candidates": 3}, clock=sim.sim.time),
         SyncReply(service="b", taken={"sampler/candidates": 2}, clock=sim.sim.time)],  # one on its way
        [SyncReply(service="a", sent={"sampler/candidates": 3}, clock=sim.sim.time),
         SyncReply(service="b", taken={"sampler/candidates": 3}, clock=sim.sim.time)],
    ])
    sim.bus.request_each = lambda topic, services, timeout: next(answers)
    sim._settle()
    assert sim.counters["lockstep.rounds"] == 2 and sim.counters["lockstep.unsettled"] == 0


def test_a_topic_first_taken_after_the_baseline_must_be_taken_in_full():
    """What was sent on it before the baseline was missed; what was sent since must all be taken."""
    base = Baseline({("b", "x"): 1}, Counter({"x": 4, "y": 2}))
    assert base.holds({("b", "x"): 1})
    assert not base.holds({("b", "x"): 1, ("c", "y"): 3})  # a y sent since, not yet taken by c
    assert base.holds({("b", "x"): 1, ("c", "y"): 2})
    assert base.off({("b", "x"): 2, ("c", "y"): 3}) == ["b x +1", "c y +1"]
