"""Diagnostics, configuration, simulator clock and metrics."""

from __future__ import annotations

from itertools import accumulate
from typing import Any, ClassVar

from pydantic import BaseModel, Field

from schemas.base import MAX_ENTRIES, Message, Name

MAX_SEQUENCED_ITEMS = 10_000  # messages of one lockstep step for one service: a few per topic
MAX_WAIT_S = 86_400.0  # a day: no lockstep step waits for a message that long


class StageTiming(BaseModel):
    count: int = 0
    last_ms: float = 0.0
    p50_ms: float = 0.0
    p95_ms: float = 0.0


class Diagnostics(Message):
    SCHEMA: ClassVar[str] = "sge.Diagnostics"
    service: Name
    uptime_s: float = 0.0
    counters: dict[Name, int] = Field(default_factory=dict, max_length=MAX_ENTRIES)
    timings: dict[Name, StageTiming] = Field(default_factory=dict, max_length=MAX_ENTRIES)


class ConfigUpdate(Message):
    """New values for a running service's configuration (a partial dict, merged and validated)."""

    SCHEMA: ClassVar[str] = "sge.ConfigUpdate"
    service: Name
    values: dict[Name, Any] = Field(default_factory=dict, max_length=MAX_ENTRIES)  # nesting and size: the codec's


class SyncReply(Message):
    """A service's answer to the simulator's lockstep query, sent once it has nothing left to do."""

    SCHEMA: ClassVar[str] = "sge.SyncReply"
    service: Name
    # per topic path: messages handled, overwritten or undecodable; messages published
    taken: dict[Name, int] = Field(default_factory=dict, max_length=MAX_ENTRIES)
    sent: dict[Name, int] = Field(default_factory=dict, max_length=MAX_ENTRIES)
    clock: float = -1.0  # s, the latest simulator clock it has received (-1: none yet)


class Sequenced(Message):
    """A sequencing simulator's request to a service: handle these messages, in this order, each
    named by its topic path and its publisher's sequence number on it (waiting up to ``wait_s`` for
    one still on its way). The answer names, the same way, what the service published meanwhile.
    ``groups``: the items in consecutive groups of these sizes (empty: one group); the answer has a
    group per group of the request, what was published after handling it. ``call`` n > 0: the n-th
    request of the step stamped ``header.stamp``, which a service that has answered it answers again
    alike without handling anything (a simulator restarted from its last step asks again); 0: none."""

    SCHEMA: ClassVar[str] = "sge.Sequenced"
    items: list[tuple[Name, int]] = Field(default_factory=list, max_length=MAX_SEQUENCED_ITEMS)
    groups: list[int] = Field(default_factory=list, max_length=MAX_SEQUENCED_ITEMS)
    wait_s: float = Field(1.0, ge=0, le=MAX_WAIT_S)
    call: int = Field(0, ge=0)

    @classmethod
    def grouped(cls, groups: list[list[tuple[str, int]]], **fields) -> Sequenced:
        return cls(items=[item for group in groups for item in group], groups=[len(g) for g in groups], **fields)

    def split(self) -> list[list[tuple[str, int]]] | None:
        """The items in their groups; None when the sizes do not split them (a malformed message)."""
        if not self.groups:
            return [list(self.items)]
        if min(self.groups) < 0 or sum(self.groups) != len(self.items):
            return None
        ends = list(accumulate(self.groups))
        return [list(self.items[end - size:end]) for size, end in zip(self.groups, ends, strict=True)]


class SimClock(Message):
    SCHEMA: ClassVar[str] = "sge.SimClock"
    real_time_factor: float = 1.0


class SimMetrics(Message):
    """The benchmark metrics, defined as the CMU exploration environment defines them."""

    SCHEMA: ClassVar[str] = "sge.SimMetrics"
    world: Name = ""
    explored_volume: float = 0.0  # m^3, 0.5 m voxels that ever held a LiDAR return
    explorable_volume: float = 0.0
    coverage: float = 0.0  # per cent of explorable
    distance: float = 0.0  # m, summed over steps >= 0.2 m
    turning: float = 0.0  # rad, the heading's changes summed over every step
    time: float = 0.0  # s since the first 0.2 m of motion
    stuck_events: int = 0
    collisions: int = 0
    goals: int = 0  # new goals the navigation stack was given
    goals_behind: int = 0  # exploration goals more than 90° off the robot's heading when given (doubling back)
    class_share: dict[Name, float] = Field(default_factory=dict, max_length=MAX_ENTRIES)  # share of path per class
