import logging
import time
from collections import Counter

from schemas import HazardPoints, Header, NavGoal, Sequenced
from schemas.keys import DELIVER, HAZARDS, METRICS, NAV_GOAL, ODOM, SYNC
from sge.bus import Bus
from sge.node import Node
from sge.state_files import CorruptState, move_aside
from sim_bridge.config import SimConfig
from sim_bridge.lockstep import Baseline, Item, Sequence
from sim_bridge.sim import STEP_SENSORS, Simulator
from sim_bridge.state import StepState
from sim_bridge.world import World


class SimNode(Node):
    """Steps the simulator on a bus timer (period dt / real_time_factor) and publishes what it returns.

    Lock-stepped (``lockstep.services``), the clock starts once every one of those services is alive,
    and each step waits until they have all handled what it published: the timer's period is then
    a cap, and the achieved real-time factor is what the slowest service allows.
    """

    name = "sim_bridge"

    def __init__(self, bus: Bus, config: SimConfig, world: World | None = None):
        super().__init__(bus, config)
        self.sim = Simulator(config, world)
        self._state = StepState(config.state_dir) if config.state_dir is not None else None
        self._restore()
        self.finished = self.sim.finished
        self.started = not config.lockstep.services
        self._baseline: Baseline | None = None  # see _settle
        self._sequence: Sequence | None = None  # see _deliver_all
        self._calls = 0  # deliveries asked for in this step, numbered so a service answers a repeated one alike
        self._gone: dict[str, float] = {}  # lock-stepped service -> bus time it vanished (see _waiting_for_restart)
        self._given_up: set[str] = set()  # vanished and not back in time: what is sent to it is lost
        if config.lockstep.services:
            bus.on_presence(self._on_presence)
        bus.subscribe(NAV_GOAL, self.on_goal)
        bus.subscribe(HAZARDS, self.on_hazards)
        if config.odometry_frame:
            bus.subscribe(ODOM, self.sim.on_odometry)
        bus.serve(METRICS, self.sim.snapshot)
        bus.timer(config.physics_dt / config.real_time_factor, self.tick)
        self.log.info("world %s (seed %d), spawn %s", self.sim.world.name, config.seed, self.sim.world.spawn)

    def _restore(self) -> None:
        """Go on from the last step a simulator before this one finished; files that do not restore are moved aside."""
        if self._state is None:
            return
        try:
            resumed = self._state.restore(self.sim)
        except CorruptState as e:
            self.counters[f"state_rejected.{e.reason}"] += 1
            moved = [move_aside(path) for path in (self._state.state_path, self._state.journal_path)]
            self.log.warning("starting at t=0: rejected state files (%s, moved to %s): %s", e.reason,
                             ", ".join(p.name for p in moved if p) or "nowhere: could not be moved", e)
            return
        if resumed is not None:
            self.counters["state_restored"] += 1
            self.log.info("resumed at t=%.1f s (step %d) from %s", resumed.time, resumed.steps, self._state.folder)

    def _save(self) -> None:
        if self._state is None:
            return
        try:
            with self.timings.stage("save"):
                self._state.save(self.sim)
        except OSError as e:
            self.count("state_save_failed", "could not save the step's state: %s", e)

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
        if self.finished or not self._ready() or self._waiting_for_restart():
            return
        if self._sequence and self._sequence.pending:  # a step a service left unfinished: it is back
            with self.timings.stage("lockstep"):
                self._deliver_all()
            self._step_done()
            return
        with self.timings.stage("step"):
            out = self.sim.step()
        self._calls = 0
        self._publish(out)
        if self.config.lockstep.services:
            with self.timings.stage("lockstep"):
                self._deliver_all() if self._sequence else self._settle()
        self._step_done()

    def _step_done(self) -> None:
        """Save the step once every service has handled it; say so once the last one is."""
        if self._sequence and self._sequence.pending:
            return
        self._save()
        if self.sim.finished:
            self.finished = True
            self.log.info("max_sim_time %.1f s reached; results in %s", self.sim.time, self.config.results_dir)

    def _ready(self) -> bool:
        """Every lock-stepped service and observer is alive (the clock has not started before)."""
        if not self.started:
            lockstep = self.config.lockstep
            missing = (set(lockstep.services) | set(lockstep.observers)) - self.bus.alive(timeout=0.5)
            if missing:
                self.count("lockstep.waiting_to_start", "clock waits for %s to be alive", ", ".join(sorted(missing)),
                           level=logging.INFO)
                return False
            if self.config.lockstep.order == "exact":
                self._sequence = self._subscriptions()
                if self._sequence is None:
                    return False
            self.started = True
            self.log.info("clock starts: %s alive (%s order)", ", ".join(self.config.lockstep.services),
                          self.config.lockstep.order)
        return True

    def _on_presence(self, service: str, alive: bool) -> None:
        if not self.started or service not in self.config.lockstep.services:
            return
        if not alive:
            self._gone.setdefault(service, self.bus.now())
            self.log.warning("%s vanished at t=%.1f s: the clock waits up to %.0f s for it to be back", service,
                             self.sim.time, self.config.lockstep.restart_wait_s)
            return
        if service in self._gone:
            again = self._sequence.restarted(service) if self._sequence else 0
            self.log.info("%s is back after %.1f s: the clock goes on (sensor samples it had taken, handed again: %d)",
                          service, self.bus.now() - self._gone.pop(service), again)
        elif service in self._given_up:
            self._given_up.discard(service)
            self.log.info("%s is back: what is sent to it is delivered again", service)

    def _waiting_for_restart(self) -> bool:
        """A lock-stepped service vanished: hold the clock until it is back or ``restart_wait_s`` has passed."""
        now, limit = self.bus.now(), self.config.lockstep.restart_wait_s
        waiting = [service for service, since in self._gone.items() if now - since < limit]
        if waiting:
            self.counters["lockstep.waiting_for_restart"] += 1
            return True
        for service in list(self._gone):
            self.count(f"lockstep.gave_up_waiting.{service}", "%s is not back after %.0f s: stepping without it",
                       service, limit)
            del self._gone[service]
            self._given_up.add(service)
        return False

    def _subscriptions(self) -> Sequence | None:
        """Who takes which topic, in the in-memory bus's order (the simulator, then the services as
        listed); None until every service has answered."""
        lockstep = self.config.lockstep
        replies = {r.service: r for r in self.bus.request_each(SYNC, lockstep.services, lockstep.reply_timeout_s)}
        missing = set(lockstep.services) - replies.keys()
        if missing:
            self.count("lockstep.waiting_to_start", "clock waits for %s to answer", ", ".join(sorted(missing)),
                       level=logging.INFO)
            return None
        takes = {self.name: self._sync_reply().taken, **{name: replies[name].taken for name in lockstep.services}}
        self.bus.published_since()  # what went out before the clock started is not part of the sequence
        return Sequence.taking(takes, self._publishers())

    def _publishers(self) -> dict[str, list[str]]:
        """Who publishes each sensor path from a handler: the configured table, but for the samples of
        this simulator's step, which no handler of its publishes."""
        table = {path: list(names) for path, names in self.config.lockstep.publishers.items()}
        for topic in STEP_SENSORS:
            table[topic.path] = [name for name in table.get(topic.path, []) if name != self.name]
        return table

    def _deliver_all(self) -> None:
        """Hand what this step published to its subscribers, and what that published to theirs, in
        the in-memory bus's order, until nothing is left: the step is then done everywhere."""
        self._sequence.published(self.bus.published_since())
        self._sequence.run(self._dispatch)

    def _dispatch(self, service: str, groups: list[list[Item]]) -> list[list[Item]] | None:
        lockstep = self.config.lockstep
        self.counters["lockstep.dispatches"] += 1
        wait_s = lockstep.call_timeout_s / 4  # for a message still on its way to the service
        if service == self.name:
            return [self._handle_group(items, wait_s) for items in groups]
        with self.timings.stage(f"deliver.{service}"):
            self._calls += 1
            request = Sequenced.grouped(groups, wait_s=wait_s, header=Header(stamp=self.sim.time), call=self._calls)
            reply = self.bus.call(DELIVER, request, service, lockstep.call_timeout_s)
        if reply is not None:
            published = reply.split()
            if published is not None and len(published) == len(groups):
                return published
            # no group per group: where its output goes in the queue is not known
            self.count(f"lockstep.ungrouped.{service}", "%s did not answer a group per group of %d: its output "
                       "joins the first", service, len(groups))
            return [list(reply.items)] + [[] for _ in groups[1:]]
        if service in self._given_up:
            self.count(f"lockstep.lost.{service}", "%s is still not back: its messages are lost", service)
            return [[] for _ in groups]
        self.count(f"lockstep.no_answer.{service}", "%s did not answer (it is down, or took over %.1f s): the step "
                   "waits up to %.0f s for it to be back", service, lockstep.call_timeout_s, lockstep.restart_wait_s)
        self._gone.setdefault(service, self.bus.now())
        return None

    def _settle(self) -> None:
        """Ask until every lock-stepped service holds this step's clock and every message sent since
        the clock started has been taken in by each service that subscribes to it.

        Each answers only once it has nothing left to do, with its counts per topic; the clock is the
        step's last message. What each has taken of a topic lags what all have sent of it by the same
        number as when the clock started (announcements made before everyone had subscribed), so no
        message is still on its way: what the step set off has gone all the way down the pipeline and
        back. That baseline is taken once the answers have not changed for ``quiet_s`` of wall time
        (two alike in a row are not enough: a large message can be on its way for several queries).
        """
        lockstep, now = self.config.lockstep, self.sim.time
        last, quiet_since, behind = None, 0.0, []
        for _ in range(lockstep.max_rounds):
            self.counters["lockstep.rounds"] += 1
            replies = {r.service: r for r in self.bus.request_each(SYNC, lockstep.services, lockstep.reply_timeout_s)}
            missing = sorted(set(lockstep.services) - replies.keys())
            for service in missing:
                self.count(f"lockstep.no_answer.{service}", "%s did not answer within %.1f s: stepping without it",
                           service, lockstep.reply_timeout_s)
            if missing:
                self._baseline = None  # a service left or hangs: count afresh once it is back
                return
            lags, sent = self._lags(replies)
            behind = sorted(name for name, r in replies.items() if r.clock < now - 1e-6)
            if lags != last:
                last, quiet_since = lags, time.monotonic()
            if behind:
                continue
            if self._baseline is not None:
                if self._baseline.holds(lags):
                    return
            elif time.monotonic() - quiet_since >= lockstep.quiet_s:
                self._baseline = Baseline(lags, sent)
                return
            else:
                time.sleep(lockstep.quiet_s / 4)
        moving = behind or (self._baseline.off(lags) if self._baseline else ["answers still changing"])
        self.count("lockstep.unsettled", "still busy after %d queries at t=%.1f s: stepping on (behind, or off the "
                   "baseline: %s)", lockstep.max_rounds, self.sim.time, ", ".join(moving))
        self._baseline = None  # what was lost stays lost: count afresh

    def _lags(self, replies: dict) -> tuple[dict[tuple[str, str], int], Counter]:
        """For each service and topic it takes: messages sent on the topic (by all) minus taken (by it);
        and what all have sent of each topic."""
        sent = Counter(self._sync_reply().sent)  # this node's own, counted as every node counts them
        for reply in replies.values():
            sent.update(reply.sent)
        lags = {(name, path): sent[path] - n for name, r in replies.items() for path, n in r.taken.items() if path in sent}
        return lags, sent

    def _publish(self, out) -> None:
        for topic, msg in out:
            self.bus.publish(topic, msg)

    def finish(self):
        """Write metrics.json and trajectory.csv now (also done periodically, at max_sim_time and on close)."""
        return self.sim.write_results()

    def close(self) -> None:
        self.finish()
        timings = self.timings.summary()
        if "lockstep" in timings:
            t, step = timings["lockstep"], timings["step"]
            asked = self.counters["lockstep.dispatches" if self._sequence else "lockstep.rounds"]
            self.log.info("lock-stepped %d steps (%s order): %.1f queries a step, waited p50 %.1f ms p95 %.1f ms "
                          "(step p50 %.1f ms)", t.count, self.config.lockstep.order, asked / max(t.count, 1),
                          t.p50_ms, t.p95_ms, step.p50_ms)
        if self._sequence and self._sequence.undeclared:
            self.log.warning("%d sensor samples came from services not in lockstep.publishers: the exact order may "
                             "have been broken before each was seen", self._sequence.undeclared)
