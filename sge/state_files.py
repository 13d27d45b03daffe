"""What every service that keeps state does with a file it cannot trust: keep it, out of the way."""

from __future__ import annotations

import os
from datetime import UTC, datetime
from pathlib import Path


class CorruptState(ValueError):
    """A state file that cannot be read back, or holds what the service never saves; ``reason`` says which."""

    def __init__(self, message: str, reason: str = "invalid"):
        super().__init__(message)
        self.reason = reason  # unreadable, malformed, checksum, version or invalid


def move_aside(path: Path) -> Path | None:
    """Rename a rejected file to ``<name>.bad-<UTC time>`` beside it (never deleted); None when that failed."""
    stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S.%fZ")
    aside = path.with_name(f"{path.name}.bad-{stamp}")
    try:
        os.rename(path, aside)
    except OSError:
        return None
    return aside


def replace_file(path: Path, text: str, fsync: bool = True) -> None:
    """Write ``text`` beside ``path`` and rename it over ``path``: a crash mid-write leaves the old file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
        if fsync:
            f.flush()
            os.fsync(f.fileno())
    os.replace(tmp, path)
