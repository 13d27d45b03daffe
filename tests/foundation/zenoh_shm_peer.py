"""Child process of test_zenoh_shm: publish a large RGB + depth pair until the parent leaves, then print counters.

``python tests/foundation/zenoh_shm_peer.py --connect tcp/127.0.0.1:PORT [--no-shm]``
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from peer_loop import publish_while_parent_is_alive  # noqa: E402

from schemas import DepthImage, Header, RgbImage  # noqa: E402
from schemas.keys import DEPTH, RGB  # noqa: E402
from sge.bus.session import ZenohBus  # noqa: E402
from sge.settings import ZenohSettings  # noqa: E402


def large_pair(seed: int = 7) -> tuple[RgbImage, DepthImage]:
    rng = np.random.default_rng(seed)
    header = Header(stamp=1.5, frame_id="camera", seq=seed)
    rgb = rng.integers(0, 256, size=(480, 640, 3), dtype=np.uint8)
    depth = rng.uniform(0.1, 20.0, size=(480, 640)).astype(np.float32)
    depth[::7, ::5] = np.nan  # no-return pixels survive the trip
    return RgbImage(header=header, data=rgb), DepthImage(header=header, data=depth)


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--connect", required=True)
    p.add_argument("--no-shm", action="store_true")
    p.add_argument("--max-seconds", type=float, default=30.0)
    args = p.parse_args()
    settings = ZenohSettings(listen=["tcp/127.0.0.1:0"], connect=[args.connect], shared_memory=not args.no_shm)
    bus = ZenohBus("robot", settings)
    bus.declare_alive("child")
    rgb, depth = large_pair()

    def publish():
        bus.publish(RGB, rgb, service="child")
        bus.publish(DEPTH, depth, service="child")

    try:
        if not publish_while_parent_is_alive(bus, publish, args.max_seconds):
            return 1
        print(json.dumps(dict(bus.counters)))
        return 0
    finally:
        bus.close()


if __name__ == "__main__":
    sys.exit(main())
