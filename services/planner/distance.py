"""Euclidean distance matrix over the robot and the goal list, updated incrementally.

Row/column 0 is the robot; every waypoint owns a slot 1..capacity. Adding a waypoint computes its
row and column only, removing one clears them, moving the robot recomputes row 0 only. The memory
is allocated once (grown by doubling if the bound is raised), as the paper's fixed-size structures.
"""

from __future__ import annotations

import heapq

import numpy as np


class DistanceMatrix:
    def __init__(self, capacity: int):
        self._points = np.zeros((capacity + 1, 3))
        self._d = np.zeros((capacity + 1, capacity + 1))
        self._used = np.zeros(capacity + 1, dtype=bool)
        self._used[0] = True
        self._free = list(range(1, capacity + 1))  # a heap: the lowest free slot is reused first
        self.computed = 0  # entries computed so far (the test checks that updates stay incremental)

    @property
    def capacity(self) -> int:
        return len(self._points) - 1

    def add(self, point) -> int:
        if not self._free:
            self._grow()
        slot = heapq.heappop(self._free)
        self._points[slot] = point
        self._used[slot] = True
        self._update_row(slot)
        return slot

    def remove(self, slot: int) -> None:
        if slot <= 0 or not self._used[slot]:
            raise KeyError(f"slot {slot} is not in use")
        self._used[slot] = False
        self._d[slot, :] = 0.0
        self._d[:, slot] = 0.0
        heapq.heappush(self._free, slot)

    def set_robot(self, point) -> None:
        self._points[0] = point
        self._update_row(0)

    def robot(self) -> np.ndarray:
        return self._points[0].copy()

    def sub(self, slots) -> np.ndarray:
        """Distances between the robot (index 0) and ``slots`` (indices 1..) in the given order."""
        index = np.concatenate(([0], np.asarray(slots, dtype=np.int64)))
        return self._d[np.ix_(index, index)].copy()

    def points(self, slots) -> np.ndarray:
        return self._points[np.asarray(slots, dtype=np.int64)].copy()

    def _update_row(self, slot: int) -> None:
        used = np.flatnonzero(self._used)
        row = np.linalg.norm(self._points[used] - self._points[slot], axis=1)
        self._d[slot, used] = row
        self._d[used, slot] = row
        self.computed += len(used)

    def _grow(self) -> None:
        old = self.capacity
        new = max(1, 2 * old)
        points, d, used = self._points, self._d, self._used
        self._points = np.zeros((new + 1, 3))
        self._d = np.zeros((new + 1, new + 1))
        self._used = np.zeros(new + 1, dtype=bool)
        self._points[: old + 1], self._d[: old + 1, : old + 1], self._used[: old + 1] = points, d, used
        for slot in range(old + 1, new + 1):
            heapq.heappush(self._free, slot)


def full_matrix(robot, points) -> np.ndarray:
    """The same matrix computed from scratch (the reference for the incremental one)."""
    everything = np.vstack([np.asarray(robot, dtype=float)[None, :], np.asarray(points, dtype=float).reshape(-1, 3)])
    return np.linalg.norm(everything[:, None, :] - everything[None, :, :], axis=-1)
