"""Child process of test_lockstep: a service that takes ``work_s`` of wall time per LiDAR scan.

``python tests/foundation/slow_follower.py --config FILE [--max-seconds N]``; on exit it writes the
stamps of the scans it handled and its counters to ``out`` (a field of its config).
"""

import json
import sys
import time
from pathlib import Path

from schemas import PointCloud
from schemas.keys import LIDAR
from sge.node import Node
from sge.runtime import main
from sge.settings import ServiceSettings, service_config


class FollowerConfig(ServiceSettings):
    model_config = service_config("follower")

    work_s: float = 0.1
    first_work_s: float = 0.0  # the first scan takes this long instead (a service compiling on first use)
    out: Path = Path("follower.json")


class FollowerNode(Node):
    name = "follower"

    def __init__(self, bus, config: FollowerConfig):
        super().__init__(bus, config)
        self.stamps: list[float] = []
        bus.subscribe(LIDAR, self.on_scan)

    def on_scan(self, scan: PointCloud) -> None:
        first = not self.stamps and self.config.first_work_s > 0
        time.sleep(self.config.first_work_s if first else self.config.work_s)  # the work a slow service does
        self.stamps.append(scan.stamp)

    def close(self) -> None:
        self.config.out.write_text(json.dumps({"stamps": self.stamps, "counters": dict(self.counters)}))


if __name__ == "__main__":
    sys.exit(main("follower", FollowerConfig, FollowerNode))
