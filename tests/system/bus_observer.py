"""Log when labels and candidates arrive, with the newest simulator clock at that moment, one JSON line each.

``python tests/system/bus_observer.py OUT.jsonl ENDPOINT [ROBOT]``: a Zenoh peer of the router at
ENDPOINT; runs until SIGTERM.
"""

import json
import sys
import time

from schemas.keys import CANDIDATES, CLOCK, LABELS
from sge.bus.session import ZenohBus
from sge.runtime import StopRequest
from sge.settings import ZenohSettings


def main(out: str, endpoint: str, robot: str = "robot") -> None:
    bus = ZenohBus(robot, ZenohSettings(mode="peer", connect=[endpoint], listen=[], shared_memory=False))
    clock = [-1.0]
    with open(out, "w", buffering=1) as f:
        def record(topic: str):
            return lambda m: f.write(json.dumps({"topic": topic, "wall": time.time(), "stamp": m.stamp,
                                                 "clock": clock[0]}) + "\n")

        bus.subscribe(CLOCK, lambda m: clock.__setitem__(0, m.stamp))
        bus.subscribe(LABELS, record("labels"))
        bus.subscribe(CANDIDATES, record("candidates"))
        stop = StopRequest("observer")
        bus.spin(stop.is_set)
    bus.close()


if __name__ == "__main__":
    main(*sys.argv[1:])
