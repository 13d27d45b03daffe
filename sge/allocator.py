"""glibc's allocator, told to keep what a streaming process frees for its next large buffers."""

from __future__ import annotations

import ctypes
import ctypes.util

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3  # glibc's malloc.h


def keep_freed_memory(heap_below: int, trim_above: int) -> bool:
    """Allocations under ``heap_below`` bytes come from the heap, which gives memory back to the system
    only past ``trim_above`` bytes free. A process that allocates and frees buffers of megabytes many times
    a second then reuses its pages, where by default each such buffer is mapped, faulted in page by page,
    zeroed and unmapped again. False where the C library has no ``mallopt`` or refuses the values."""
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c")).mallopt
    except (OSError, AttributeError, TypeError):
        return False
    return mallopt(M_MMAP_THRESHOLD, heap_below) == 1 and mallopt(M_TRIM_THRESHOLD, trim_above) == 1
