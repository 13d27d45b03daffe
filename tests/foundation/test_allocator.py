"""The allocator tuning of processes that stream large buffers (the recorder): freed buffers are reused,
not faulted in anew. Each case runs in its own process, since the tuning is process-wide."""

from __future__ import annotations

import subprocess
import sys

import pytest

STREAM = """
import random, resource, sys
from sge.allocator import keep_freed_memory
if sys.argv[1] == "tuned":
    assert keep_freed_memory(32 << 20, 64 << 20)
rng = random.Random(0)
def stream(samples):
    chunk = bytearray()
    for _ in range(samples):
        chunk += b"x" * rng.randrange(200_000, 1_300_000)  # a sample copied out of Zenoh, into the chunk
        if len(chunk) > 4 << 20:
            written = bytes(chunk)  # the chunk compressed and written
            chunk = bytearray()
stream(50)
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
stream(200)
print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
"""


def page_faults(mode: str) -> int:
    out = subprocess.run([sys.executable, "-c", STREAM, mode], capture_output=True, text=True, check=True)
    return int(out.stdout)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc's mallopt")
def test_a_tuned_process_reuses_its_freed_buffers_instead_of_faulting_in_new_pages():
    default, tuned = page_faults("default"), page_faults("tuned")
    assert default > 5_000  # 200 samples of 0.2-1.3 MB: tens of thousands of 4 KB pages mapped anew
    assert tuned < default / 20
