"""One small bus interface with two implementations: Zenoh and an in-memory deterministic bus."""

from sge.bus.base import Bus, key_matches
from sge.bus.memory import MemoryBus, MemoryHub

__all__ = ["Bus", "MemoryBus", "MemoryHub", "key_matches"]
