"""The supervisor's state on disk: JSON files, each written whole and renamed into place.

``supervisor.json`` is written with fsync whenever a decision changed (goal, taboo, graph): what a
restart must never lose, even to a power cut. The periodic saves of slow-changing state (the explored
set, the robot's position, the clock) alternate between two ``supervisor.recent.N.json`` without
fsync, renamed onto a name that no longer exists (ext4 flushes a file renamed over another): ~0.5 ms
instead of ~10. A killed process loses nothing (the page cache survives it), a power cut at worst the
last seconds of those. A recent file names the durable file it extends (a digest of its text) and a
sequence number; the newest that reads back whole and extends the current durable file is used.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

STATE_FILE = "supervisor.json"
RECENT_FILES = ("supervisor.recent.0.json", "supervisor.recent.1.json")
STATE_VERSION = 1


class CorruptState(ValueError):
    """The state file exists but cannot be read back."""


def state_path(state_dir: Path) -> Path:
    return Path(state_dir) / STATE_FILE


def recent_paths(state_dir: Path) -> list[Path]:
    return [Path(state_dir) / name for name in RECENT_FILES]


def encode_state(state: dict, encoded: dict[str, str] | None = None) -> str:
    """The file's text: ``state`` plus fields given already JSON-encoded (large, cached by their owner)."""
    text = json.dumps({"version": STATE_VERSION, **state})
    extra = "".join(f", {json.dumps(key)}: {value}" for key, value in (encoded or {}).items())
    return text[:-1] + extra + "}"


def decode_state(text: str, where: Path) -> dict:
    try:
        state = json.loads(text)
    except json.JSONDecodeError as e:
        raise CorruptState(f"{where}: {e}") from e
    if not isinstance(state, dict) or state.pop("version", None) != STATE_VERSION:
        raise CorruptState(f"{where}: not a version {STATE_VERSION} supervisor state")
    return state


def digest(text: str | None) -> str | None:
    return None if text is None else hashlib.blake2b(text.encode(), digest_size=16).hexdigest()


def write_durably(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_fresh(path: Path, text: str) -> None:
    """Without fsync, onto a name removed first: the other recent file stands meanwhile."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w") as f:
        f.write(text)
    path.unlink(missing_ok=True)
    os.rename(tmp, path)


def read_text(path: Path) -> str | None:
    try:
        return path.read_text()
    except FileNotFoundError:
        return None
    except OSError as e:
        raise CorruptState(f"{path}: {e}") from e


class StateFiles:
    def __init__(self, state_dir: Path):
        self.dir = Path(state_dir)
        self.base: str | None = None  # digest of the durable file that recent saves extend; set by load()
        self.seq = 0  # of the last recent save
        self.recent_unreadable = False  # the last load found a recent file it could not read

    def save(self, state: dict, encoded: dict[str, str] | None = None, durable: bool = True) -> None:
        if durable:
            text = encode_state(state, encoded)
            write_durably(state_path(self.dir), text)
            self.base = digest(text)
        else:
            self.seq += 1
            text = encode_state({"base": self.base, "seq": self.seq, **state}, encoded)
            write_fresh(recent_paths(self.dir)[self.seq % len(RECENT_FILES)], text)

    def load(self) -> dict | None:
        """The latest saved state, None when there is none; CorruptState when the durable file is unreadable."""
        path = state_path(self.dir)
        text = read_text(path)
        self.base = digest(text)
        durable = None if text is None else decode_state(text, path)
        recent = self._recent()
        self.seq = max((r["seq"] for r in recent), default=0)
        extending = [r for r in recent if r["base"] == self.base]
        if not extending:
            return durable
        newest = max(extending, key=lambda r: r["seq"])
        return {key: value for key, value in newest.items() if key not in ("base", "seq")}

    def _recent(self) -> list[dict]:
        self.recent_unreadable = False
        found = []
        for path in recent_paths(self.dir):
            try:
                text = read_text(path)
                state = None if text is None else decode_state(text, path)
            except CorruptState:
                self.recent_unreadable = True
                continue
            if state is not None and "base" in state and isinstance(state.get("seq"), int):
                found.append(state)
        return found


def save_state(state_dir: Path, state: dict, encoded: dict[str, str] | None = None) -> None:
    StateFiles(state_dir).save(state, encoded, durable=True)


def load_state(state_dir: Path) -> dict | None:
    return StateFiles(state_dir).load()
