"""Child process of test_zenoh_integration: publish one example of every schema on its key until the parent leaves.

``python tests/foundation/zenoh_peer.py --connect tcp/127.0.0.1:PORT``
"""

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from messages import example  # noqa: E402
from peer_loop import publish_while_parent_is_alive  # noqa: E402

from schemas.keys import TOPICS  # noqa: E402
from sge.bus.session import ZenohBus  # noqa: E402
from sge.settings import ZenohSettings  # noqa: E402


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--connect", required=True)
    p.add_argument("--max-seconds", type=float, default=30.0)
    args = p.parse_args()
    bus = ZenohBus("robot", ZenohSettings(mode="peer", listen=["tcp/127.0.0.1:0"], connect=[args.connect]))
    bus.declare_alive("child")
    messages = [(topic, example(topic.model, salt=i)) for i, topic in enumerate(TOPICS)]

    def publish():
        for topic, msg in messages:
            bus.publish(topic, msg, service="child")

    try:
        return 0 if publish_while_parent_is_alive(bus, publish, args.max_seconds) else 1
    finally:
        bus.close()


if __name__ == "__main__":
    sys.exit(main())
