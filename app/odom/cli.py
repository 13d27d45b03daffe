"""``sge odom``: LiDAR odometry evaluation."""

from __future__ import annotations

from app.odom import evaluate


def main(argv: list[str] | None = None) -> int:
    argv = list(argv or [])
    if not argv or argv[0] != "eval":
        print("usage: sge odom eval (--world W --seed S --seconds T | --scans DIR [--poses FILE]) [--help]\n\n"
              "  eval     KISS-ICP's estimate against ground truth: ATE, drift, KITTI relative error, time")
        return 0 if not argv or argv[0] in ("-h", "--help") else 2
    return evaluate.main(argv[1:])
