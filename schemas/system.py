"""Diagnostics, configuration, simulator clock and metrics."""

from __future__ import annotations

from typing import Any, ClassVar

from pydantic import BaseModel, Field

from schemas.base import Message


class StageTiming(BaseModel):
    count: int = 0
    last_ms: float = 0.0
    p50_ms: float = 0.0
    p95_ms: float = 0.0


class Diagnostics(Message):
    SCHEMA: ClassVar[str] = "sge.Diagnostics"
    service: str
    uptime_s: float = 0.0
    counters: dict[str, int] = Field(default_factory=dict)
    timings: dict[str, StageTiming] = Field(default_factory=dict)


class ConfigUpdate(Message):
    """New values for a running service's configuration (a partial dict, merged and validated)."""

    SCHEMA: ClassVar[str] = "sge.ConfigUpdate"
    service: str
    values: dict[str, Any] = Field(default_factory=dict)


class SyncReply(Message):
    """A service's answer to the simulator's lockstep query, sent once it has nothing left to do."""

    SCHEMA: ClassVar[str] = "sge.SyncReply"
    service: str
    taken: dict[str, int] = Field(default_factory=dict)  # per topic path: messages handled, overwritten or undecodable
    sent: dict[str, int] = Field(default_factory=dict)  # per topic path: messages published
    clock: float = -1.0  # s, the latest simulator clock it has received (-1: none yet)


class Sequenced(Message):
    """A sequencing simulator's request to a service: handle these messages, in this order, each
    named by its topic path and its publisher's sequence number on it (waiting up to ``wait_s`` for
    one still on its way). The answer names, the same way, what the service published meanwhile."""

    SCHEMA: ClassVar[str] = "sge.Sequenced"
    items: list[tuple[str, int]] = Field(default_factory=list)
    wait_s: float = 1.0


class SimClock(Message):
    SCHEMA: ClassVar[str] = "sge.SimClock"
    real_time_factor: float = 1.0


class SimMetrics(Message):
    """The benchmark metrics, defined as the CMU exploration environment defines them."""

    SCHEMA: ClassVar[str] = "sge.SimMetrics"
    world: str = ""
    explored_volume: float = 0.0  # m^3, 0.5 m voxels that ever held a LiDAR return
    explorable_volume: float = 0.0
    coverage: float = 0.0  # per cent of explorable
    distance: float = 0.0  # m, summed over steps >= 0.2 m
    time: float = 0.0  # s since the first 0.2 m of motion
    stuck_events: int = 0
    collisions: int = 0
    class_share: dict[str, float] = Field(default_factory=dict)  # share of path per class
