"""``sge replay FILE``: republish an SGE recording (MCAP) or a robot's ROS 1/2 bag on the bus, with its
timing, so that any service can be rerun on recorded data.

An SGE recording is replayed in the order its messages were sent and paced by their send times (MCAP's
publish time: the publishers' Zenoh timestamps, on this machine's wall clock; the recorder's receive time
in recordings made before that was kept), a bag by its receive times; ``--rate 10`` plays them ten times
as fast as they were recorded. The messages' own stamps are not used: they are on several clocks (the
simulator's, a service's for its diagnostics). A bag's topics are mapped to SGE's by
the ROS 2 bridge's topic table (``--map``, a ros2_bridge YAML; the CMU autonomy stack's topics by
default). The file is only read.

``--lockstep sampler,validator,planner`` keeps step with those services (``app.bridges.stepping``): each
handles every message it takes before the replay reads on, so a replay at any rate drives them as live.
"""

from __future__ import annotations

import argparse
import heapq
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from app import preflight
from app.access import PUBLISHERS
from app.bridges.recording import Gaps, Recorded, Report, profile, read_recording
from app.bridges.stepping import NotSequenced, Stepper
from app.launch_config import NATIVE_ROUTER_LISTEN
from schemas import Message
from schemas.keys import CLOCK, Topic
from sge.bus.base import key_matches
from sim_bridge.reading import is_mcap
from sim_bridge.ros2.bags import BagError, read_bag
from sim_bridge.ros2.config import Ros2Config

START_WAIT_S = 30.0  # for --wait-for: how long the services may take to come up
LINK_WAIT_S = 5.0  # for the first peer or router
DECLARATIONS_S = 0.5  # after the first link, for the subscribers' declarations to arrive
CLOSE_GRACE_S = 1.0  # after the last message, before the session closes
REORDER_WINDOW_S = 1.0  # longer than any message takes from its publisher to the recorder


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = preflight.Parser(prog="sge replay", description="republish a recording or a ROS bag on the bus")
    p.add_argument("file", type=Path, help="an SGE recording (.mcap), a ROS 1 .bag, or a ROS 2 bag folder")
    pace = p.add_mutually_exclusive_group()
    pace.add_argument("--rate", type=preflight.positive, default=1.0,
                      help="times as fast as it was recorded (default 1)")
    pace.add_argument("--fast", action="store_true", help="as fast as it reads, no waiting")
    p.add_argument("--keys", default="**", help="replay the keys under sge/<robot>/ that match (default all)")
    p.add_argument("--skip", action="append", default=[], metavar="PATTERN",
                   help="leave out the keys that match, e.g. 'planner/**' to rerun the planner; repeatable")
    p.add_argument("--map", type=Path, help="a bag's topic table: a ros2_bridge YAML (default: CMU stack topics)")
    p.add_argument("--connect", type=preflight.endpoint, default=NATIVE_ROUTER_LISTEN, help="the Zenoh router")
    p.add_argument("--robot", type=preflight.key_chunk, default="robot", help="publish under sge/<robot>/")
    p.add_argument("--wait-for", action="append", default=[], metavar="SERVICE",
                   help="start once this service is alive on the bus; repeatable")
    p.add_argument("--lockstep", type=preflight.service_names, default=[], metavar="SERVICE,...",
                   help="keep step with these services (run with sequenced: true): each handles every message "
                        "it takes before the replay goes on; --rate is then a cap")
    return p.parse_args(argv)


def recorded(path: Path, args: argparse.Namespace, report: Report) -> Iterator[tuple[float, Topic, str | None, Message]]:
    """(pacing time in s, topic, service, message): an SGE recording in the order it was sent, a bag in file order."""
    if path.is_file() and is_mcap(path) and profile(path) not in ("ros1", "ros2"):
        for r in in_sent_order(read_recording(path, report)):
            yield r.publish_time_ns * 1e-9, r.topic, r.service, r.msg
        return
    inputs, gaps = Ros2Config.load(args.map).inputs if args.map else None, Gaps(path, report)
    for time_ns, topic, msg in read_bag(path, inputs, report):
        gaps.see(topic.path, topic, time_ns)
        yield time_ns * 1e-9, topic, None, msg


def in_sent_order(records: Iterator[Recorded], window_s: float = REORDER_WINDOW_S) -> Iterator[Recorded]:
    """The records by their publishers' send times: a record is let go once one received ``window_s`` later
    has been read (the recorder receives in another order: Zenoh's priorities let control messages overtake
    large frames sent before them). Records sent at the same time keep their file order."""
    waiting: list[tuple[int, int, Recorded]] = []
    for n, r in enumerate(records):
        heapq.heappush(waiting, (r.publish_time_ns, n, r))
        while waiting[0][0] < r.log_time_ns - window_s * 1e9:
            yield heapq.heappop(waiting)[2]
    while waiting:
        yield heapq.heappop(waiting)[2]


class Pacer:
    """Sleeps so that pacing time ``t`` comes ``(t - first) / rate`` after the start; a time that goes
    back (streams stamped out of order) is sent at once."""

    def __init__(self, rate: float | None):
        self.rate = rate
        self.first: float | None = None
        self.start = time.monotonic()

    def wait(self, t: float) -> None:
        if self.rate is None:
            return
        if self.first is None:
            self.first, self.start = t, time.monotonic()
        delay = self.start + (t - self.first) / self.rate - time.monotonic()
        if delay > 0:
            time.sleep(delay)


class Span:
    """The first and the latest of a series of times."""

    def __init__(self):
        self.first: float | None = None
        self.last: float | None = None

    def add(self, t: float) -> None:
        self.first = t if self.first is None else self.first
        self.last = t

    def per(self, seconds: float) -> float | None:
        """How much of the series passed per second of ``seconds``; None when there is nothing to say."""
        return (self.last - self.first) / seconds if self.first is not None and seconds > 0 else None


def selected(args: argparse.Namespace, topic: Topic, service: str | None) -> bool:
    path = topic.path if service is None else f"{topic.path}/{service}"
    return key_matches(args.keys, path) and not any(key_matches(skip, path) for skip in args.skip)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    if not args.file.exists():
        print(f"sge replay: {args.file}: no such file", file=sys.stderr)
        return 2
    from sge.bus.session import ZenohBus  # here: `sge replay --help` needs no transport
    from sge.settings import ZenohSettings

    bus = ZenohBus(args.robot, ZenohSettings(mode="peer", connect=[args.connect], listen=["tcp/127.0.0.1:0"]))
    report, sent, left_out, stepper = Report(), 0, 0, None
    paced, clocks = Span(), Span()  # the pacing times replayed; the simulator's clock
    try:
        await_link(bus)
        if not wait_for(bus, [*args.wait_for, *args.lockstep]):
            return 2
        stepper = Stepper(bus, args.lockstep, PUBLISHERS) if args.lockstep else None
        pacer, started = Pacer(None if args.fast else args.rate), time.monotonic()
        for t, topic, service, msg in recorded(args.file, args, report):
            if stepper and stepper.replaces(topic, service):
                stepper.left_out(topic)
                left_out += 1
                continue
            if not selected(args, topic, service):
                left_out += 1
                continue
            pacer.wait(t)
            if stepper:
                stepper.before(topic)
            bus.publish(topic, msg, service)
            sent += 1
            paced.add(t)
            if topic is CLOCK:
                clocks.add(msg.stamp)
        if stepper:
            stepper.flush()
    except (BagError, NotSequenced) as e:
        print(f"sge replay: {e}", file=sys.stderr)
        return 2
    finally:
        time.sleep(CLOSE_GRACE_S)  # let the last control messages leave before the session closes
        bus.close()
    gaps, wall = report.counts.pop("gap", 0), time.monotonic() - started
    problems = sum(report.counts.values())
    sim_rate = f", sim time {clocks.per(wall):.2f}x real time" if clocks.per(wall) else ""
    print(f"sge replay: {sent} messages replayed from {args.file} in {wall:.1f} s ({paced.per(wall) or 0:.2f}x as "
          f"recorded{sim_rate}), "
          f"{left_out} left out (--keys, --skip, --lockstep), {problems} unreadable"
          + (f" ({', '.join(f'{k} {v}' for k, v in sorted(report.counts.items()))})" if problems else "")
          + (f", {gaps} gaps in sensor streams (replayed with their timing)" if gaps else "")
          + (f"; kept step with {', '.join(args.lockstep)}: {stepper.dispatches} deliveries, "
             f"{sum(stepper.lost.values())} messages unanswered" if stepper else ""),
          file=sys.stderr)
    return 0 if sent else 1


def await_link(bus) -> None:
    """Wait a little for the first peer or router, then for its subscriptions to arrive: a message
    published before a subscriber's declaration reaches this session goes nowhere. With nobody there
    the replay goes on (whoever joins later gets what is published from then on)."""
    end = time.monotonic() + LINK_WAIT_S
    while not bus.linked():
        if time.monotonic() > end:
            print(f"sge replay: no peer or router after {LINK_WAIT_S:.0f} s; replaying anyway", file=sys.stderr)
            return
        time.sleep(0.05)
    time.sleep(DECLARATIONS_S)


def wait_for(bus, services: list[str]) -> bool:
    end = time.monotonic() + START_WAIT_S
    while missing := set(services) - bus.alive(timeout=0.5):
        if time.monotonic() > end:
            print(f"sge replay: {', '.join(sorted(missing))} not alive after {START_WAIT_S:.0f} s", file=sys.stderr)
            return False
    return True
