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


@dataclass(frozen=True)
class TabooEntry:
    centre: tuple[float, float, float]
    half_size: float
    created: float
    expires: float


class TabooStore:
    def __init__(self) -> None:
        self.entries: list[TabooEntry] = []

    def add(self, centre: np.ndarray, volume: float, now: float, duration: float) -> TabooEntry:
        entry = TabooEntry(tuple(float(v) for v in centre), volume ** (1.0 / 3.0) / 2.0, now, now + duration)
        self.entries.append(entry)
        return entry

    def prune(self, now: float) -> bool:
        """Drop entries whose timer ran out; True when something was removed."""
        kept = [e for e in self.entries if e.expires > now]
        changed = len(kept) != len(self.entries)
        self.entries = kept
        return changed

    def message(self, now: float) -> TabooList:
        return TabooList(
            header=Header(stamp=now),
            centres=np.array([e.centre for e in self.entries], dtype=np.float64).reshape(-1, 3),
            half_sizes=np.array([e.half_size for e in self.entries], dtype=np.float64),
            expires=np.array([e.expires for e in self.entries], dtype=np.float64),
        )

    def to_state(self) -> list[dict]:
        return [asdict(e) for e in self.entries]

    @classmethod
    def from_state(cls, state: list[dict]) -> TabooStore:
        store = cls()
        store.entries = [
            TabooEntry(checks.point(e["centre"]), checks.length(e["half_size"]), checks.number(e["created"]),
                       checks.number(e["expires"]))
            for e in checks.items(state)
        ]
        return store

    def __len__(self) -> int:
        return len(self.entries)
