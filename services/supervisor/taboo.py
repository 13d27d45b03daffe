"""Taboo regions: cubes around failed goals, each with its own expiry in message time."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from schemas import Header, TabooList
from services.supervisor import checks


def taboo_duration(
    t_planned: float, t_remaining: float, c: float, minimum: float, maximum: float | None = None
) -> float:
    """The paper's ban length c * (t_planned - t'_planned)^2, floored at ``minimum`` (and capped)."""
    duration = max(minimum, c * (t_planned - t_remaining) ** 2)
    return duration if maximum is None else min(duration, maximum)


def fitted_half_size(target: np.ndarray, points: np.ndarray | None, half_size: float, min_half_size: float,
                     band: tuple[float, float] = (0.2, 1.2)) -> float:
    """The cube's half side: ``half_size``, narrowed to the free space around the failed goal (the
    horizontal distance to the nearest return between ``band`` m above it), not below ``min_half_size``.
    A goal that failed in a doorway then bans the doorway, not the rooms on either side of it."""
    if points is None or not len(points):
        return half_size
    rise = points[:, 2] - target[2]
    near = points[(rise >= band[0]) & (rise <= band[1]), :2]
    if not len(near):
        return half_size
    clearance = float(np.min(np.linalg.norm(near - target[:2], axis=1)))
    return float(np.clip(clearance, min_half_size, half_size))


@dataclass(frozen=True)
class TabooEntry:
    centre: tuple[float, float, float]
    half_size: float
    created: float
    expires: float
    retried: bool = False  # made where a region was lifted before completion: it stays to its expiry


class TabooStore:
    def __init__(self) -> None:
        self.entries: list[TabooEntry] = []
        self.lifted: list[tuple[float, float, float]] = []  # centres of regions lifted before completion

    def add(self, centre: np.ndarray, half_size: float, now: float, duration: float) -> TabooEntry:
        centre = tuple(float(v) for v in centre)
        retried = any(max(abs(a - b) for a, b in zip(centre, c, strict=True)) <= half_size for c in self.lifted)
        entry = TabooEntry(centre, half_size, now, now + duration, retried)
        self.entries.append(entry)
        return entry

    def prune(self, now: float) -> bool:
        """Drop entries whose timer ran out; True when something was removed."""
        kept = [e for e in self.entries if e.expires > now]
        changed = len(kept) != len(self.entries)
        self.entries = kept
        return changed

    def liftable(self) -> bool:
        return any(not e.retried for e in self.entries)

    def lift(self) -> int:
        """Before completion: drop the regions that may shut off the rest of the site, each place once
        (a goal that fails there again makes a region that stays); returns how many were dropped."""
        lifted = [e for e in self.entries if not e.retried]
        self.lifted += [e.centre for e in lifted]
        self.entries = [e for e in self.entries if e.retried]
        return len(lifted)

    def message(self, now: float) -> TabooList:
        return TabooList(
            header=Header(stamp=now),
            centres=np.array([e.centre for e in self.entries], dtype=np.float64).reshape(-1, 3),
            half_sizes=np.array([e.half_size for e in self.entries], dtype=np.float64),
            expires=np.array([e.expires for e in self.entries], dtype=np.float64),
        )

    def to_state(self) -> dict:
        return {"entries": [asdict(e) for e in self.entries], "lifted": [list(c) for c in self.lifted]}

    @classmethod
    def from_state(cls, state: dict | list) -> TabooStore:
        """Also a list of entries alone, as files written before regions could be lifted hold."""
        state = {"entries": state} if isinstance(state, list) else checks.exactly(dict, state)
        store = cls()
        store.entries = [_entry(checks.exactly(dict, e)) for e in checks.items(state["entries"])]
        store.lifted = [checks.point(c) for c in checks.items(state.get("lifted", []))]
        return store

    def __len__(self) -> int:
        return len(self.entries)


def _entry(e: dict) -> TabooEntry:
    return TabooEntry(checks.point(e["centre"]), checks.length(e["half_size"]), checks.number(e["created"]),
                      checks.number(e["expires"]), checks.exactly(bool, e.get("retried", False)))
