"""The loop both Zenoh child processes run: publish while the parent is alive, stop once it has left."""

import time


def publish_while_parent_is_alive(bus, publish, max_seconds: float) -> bool:
    """Call ``publish()`` every 0.2 s while the "parent" liveliness token is up; True once the parent has
    come and gone, False if ``max_seconds`` ran out first."""
    deadline, seen_parent = time.monotonic() + max_seconds, False
    while time.monotonic() < deadline:
        parent_here = "parent" in bus.alive(timeout=0.3)
        if seen_parent and not parent_here:
            return True
        seen_parent |= parent_here
        if parent_here:
            publish()
        time.sleep(0.2)
    return False
