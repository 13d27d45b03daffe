"""``sge service NAME ...``: run one service in the foreground, as ``python -m services.NAME`` does."""

from __future__ import annotations

import runpy
import sys

from app.services import SERVICES


def main(argv: list[str]) -> int:
    if not argv or argv[0] not in SERVICES:
        print(f"usage: sge service {{{','.join(SERVICES)}}} [--config FILE] [--dump-config] ...", file=sys.stderr)
        return 2
    sys.argv = [f"sge-{argv[0]}", *argv[1:]]
    runpy.run_module(SERVICES[argv[0]].module, run_name="__main__")
    return 0
