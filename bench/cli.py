"""``sge bench NAME``: run one benchmark; each module has ``main(argv)``."""

from __future__ import annotations

import importlib
import sys

BENCHMARKS = {
    "codec": "bench.codec",
    "sim": "bench.sim",
    "sampler": "bench.sampler",
    "planner": "bench.planner",
    "exploration": "bench.exploration",
    "latency": "bench.latency",
    "manager": "bench.manager",
    "seg": "bench.seg",
    "faults": "bench.faults",
    "fuzz": "bench.fuzz",
    "restart": "bench.restart",
    "odom": "bench.odom",
    "replay": "bench.replay",
    "record": "bench.record",
}


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in BENCHMARKS:
        print(f"usage: sge bench {{{','.join(BENCHMARKS)}}} [args]", file=sys.stderr)
        return 2
    return int(importlib.import_module(BENCHMARKS[argv[0]]).main(argv[1:]) or 0)
