"""Latency from a camera frame to the first plan containing a waypoint sampled from it, per stage.

Measured in one process on one clock (the monitor's): the arrival of the frame's labels from the
simulator, then the segmentation output, the candidates, the validated waypoints and the plan
with the same source stamp. Wall time here is measurement only.
"""

from __future__ import annotations

import time

import numpy as np

from schemas import Plan, ValidatedWaypoints, WaypointCandidates
from schemas.keys import CANDIDATES, LABELS, LABELS_GT, PLAN, WAYPOINTS
from sge.bus import Bus

STAGES = ("segmentation", "sampler", "validator", "planner")


class LatencyProbe:
    def __init__(self, bus: Bus, clock=time.perf_counter):
        self.clock = clock
        self.arrivals: dict[str, dict[float, float]] = {k: {} for k in ("frame", *STAGES)}
        bus.subscribe(LABELS_GT, lambda m: self._mark("frame", m.stamp))
        bus.subscribe(LABELS, lambda m: self._mark("segmentation", m.stamp))
        bus.subscribe(CANDIDATES, self._on_candidates)
        bus.subscribe(WAYPOINTS, self._on_waypoints)
        bus.subscribe(PLAN, self._on_plan)

    def _mark(self, stage: str, stamp: float) -> None:
        self.arrivals[stage].setdefault(round(stamp, 6), self.clock())

    def _on_candidates(self, msg: WaypointCandidates) -> None:
        if len(msg.points):
            self._mark("sampler", msg.stamp)

    def _on_waypoints(self, msg: ValidatedWaypoints) -> None:
        if len(msg.points):
            self._mark("validator", msg.stamp)

    def _on_plan(self, msg: Plan) -> None:
        for stamp in np.unique(msg.source_stamps):
            self._mark("planner", float(stamp))

    def report(self) -> dict:
        frames = self.arrivals["frame"]
        rows = []
        for stamp in self.arrivals["planner"]:
            marks = [frames.get(stamp)] + [self.arrivals[s].get(stamp) for s in STAGES]
            if all(m is not None for m in marks) and np.all(np.diff(marks) >= 0):
                rows.append(np.diff(marks))
        if not rows:
            return {"frames_measured": 0}
        stages = np.array(rows) * 1e3
        total = stages.sum(axis=1)
        return {
            "frames_measured": len(rows),
            "frames_seen": len(frames),
            "p50_ms": float(np.percentile(total, 50)),
            "p95_ms": float(np.percentile(total, 95)),
            "stage_p50_ms": {s: float(np.percentile(stages[:, i], 50)) for i, s in enumerate(STAGES)},
            "stage_share": {s: float(stages[:, i].sum() / total.sum()) for i, s in enumerate(STAGES)},
        }
