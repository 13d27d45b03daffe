"""``sge service NAME ...``: run one service in the foreground, as ``python -m services.NAME`` does."""

from __future__ import annotations

import runpy
import sys

from app.services import EXTRAS, ROUTER, SERVICES

RUNNABLE = {**SERVICES, **{name: s for name, s in EXTRAS.items() if s is not ROUTER}}


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in RUNNABLE:
        print(f"usage: sge service {{{','.join(RUNNABLE)}}} [--config FILE] [--dump-config] ...", file=sys.stderr)
        return 2
    sys.argv = [f"sge-{argv[0]}", *argv[1:]]
    runpy.run_module(RUNNABLE[argv[0]].module, run_name="__main__")
    return 0
