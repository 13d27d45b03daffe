"""``sge seg``: the learned segmentation's data set, training and evaluation."""

from __future__ import annotations

import importlib

COMMANDS = {
    "dataset": ("app.seg.dataset", "render RGB + label frames of many worlds, seeds and looks"),
    "train": ("app.seg.train", "train the network (resumable) and write weights with a model card"),
    "eval": ("app.seg.evaluate", "per-class IoU, mIoU and traversable IoU on world seeds"),
}


def main(argv: list[str] | None = None) -> int:
    argv = list(argv or [])
    if not argv or argv[0] not in COMMANDS:
        print("usage: sge seg {" + ",".join(COMMANDS) + "} [--help]\n")
        for name, (_, help_) in COMMANDS.items():
            print(f"  {name:<8} {help_}")
        return 0 if not argv or argv[0] in ("-h", "--help") else 2
    return int(importlib.import_module(COMMANDS[argv[0]][0]).main(argv[1:]) or 0)
