"""The supervisor's state on disk: one JSON file, replaced atomically so a crash never leaves half of it."""

from __future__ import annotations

import json
import os
from pathlib import Path

STATE_FILE = "supervisor.json"
STATE_VERSION = 1


class CorruptState(ValueError):
    """The state file exists but cannot be read back."""


def state_path(state_dir: Path) -> Path:
    return Path(state_dir) / STATE_FILE


def save_state(state_dir: Path, state: dict) -> None:
    path = state_path(state_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        json.dump({"version": STATE_VERSION, **state}, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_state(state_dir: Path) -> dict | None:
    path = state_path(state_dir)
    if not path.exists():
        return None
    try:
        state = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise CorruptState(f"{path}: {e}") from e
    if not isinstance(state, dict) or state.pop("version", None) != STATE_VERSION:
        raise CorruptState(f"{path}: not a version {STATE_VERSION} supervisor state")
    return state
