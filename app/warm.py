"""``python -m app.warm``: compile every numba kernel into its on-disk cache (NUMBA_CACHE_DIR), as an image build does."""

from __future__ import annotations

import time

from services.planner import polish
from services.sampler.config import SamplerConfig
from services.sampler.core import warm_up


def main() -> None:
    started = time.monotonic()
    polish.warm_up()
    warm_up(SamplerConfig())
    print(f"warm: planner polish and sampler kernels compiled in {time.monotonic() - started:.1f} s")


if __name__ == "__main__":
    main()
