"""Poses by stamp, for looking up where a sensor was when it captured a frame."""

from __future__ import annotations

import bisect

from schemas import Pose


class StalePose(LookupError):
    """No pose close enough in time to the scan."""


class PoseBuffer:
    """Poses by stamp; lookup returns the nearest one within a tolerance."""

    def __init__(self, size: int):
        self.size = size
        self.stamps: list[float] = []
        self.poses: list[Pose] = []

    def add(self, stamp: float, pose: Pose) -> None:
        i = bisect.bisect(self.stamps, stamp)
        self.stamps.insert(i, stamp)
        self.poses.insert(i, pose)
        if len(self.stamps) > self.size:
            del self.stamps[0], self.poses[0]

    def at(self, stamp: float, tolerance: float) -> Pose:
        if not self.stamps:
            raise StalePose("no pose received yet")
        i = bisect.bisect(self.stamps, stamp)
        best = min((j for j in (i - 1, i) if 0 <= j < len(self.stamps)), key=lambda j: abs(self.stamps[j] - stamp))
        if abs(self.stamps[best] - stamp) > tolerance:
            raise StalePose(f"nearest pose is {abs(self.stamps[best] - stamp):.3f} s from the stamp {stamp:.3f}")
        return self.poses[best]

    def covering(self, start: float, end: float, tolerance: float) -> tuple[list[float], list[Pose]]:
        """The poses from the last one at or before ``start`` to the first at or after ``end`` (for
        interpolating over a sweep); StalePose when either end has none within the tolerance."""
        self.at(start, tolerance), self.at(end, tolerance)
        first = max(bisect.bisect_right(self.stamps, start) - 1, 0)
        last = min(bisect.bisect_left(self.stamps, end), len(self.stamps) - 1)
        return self.stamps[first : last + 1], self.poses[first : last + 1]
