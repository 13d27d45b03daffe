"""The supervisor's state on disk: JSON files, each written whole and renamed into place.

``supervisor.json`` is written with fsync whenever a decision changed (goal, taboo, graph): what a
restart must never lose, even to a power cut. The periodic saves of slow-changing state (the explored
set, the robot's position, the clock) alternate between two ``supervisor.recent.N.json`` without
fsync, renamed onto a name that no longer exists (ext4 flushes a file renamed over another): ~0.5 ms
instead of ~10. A killed process loses nothing (the page cache survives it), a power cut at worst the
last seconds of those. A recent file names the durable file it extends (a digest of its text) and a
sequence number; the newest that reads back whole and extends the current durable file is used.

A file that cannot be read back or that the restore refuses is moved aside (renamed, never deleted)
and the next newest is tried: the recent files extending the durable one, the durable one, then
older recent files. When the durable file is lost, the recent files are the newest state there is.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from services.supervisor.errors import CorruptState
from sge.state_files import move_aside, replace_file

STATE_FILE = "supervisor.json"
RECENT_FILES = ("supervisor.recent.0.json", "supervisor.recent.1.json")
STATE_VERSION = 1


def state_path(state_dir: Path) -> Path:
    return Path(state_dir) / STATE_FILE


def recent_paths(state_dir: Path) -> list[Path]:
    return [Path(state_dir) / name for name in RECENT_FILES]


def encode_state(state: dict, encoded: dict[str, str] | None = None) -> str:
    """The file's text: ``state`` plus fields given already JSON-encoded (large, cached by their owner)."""
    text = json.dumps({"version": STATE_VERSION, **state})
    extra = "".join(f", {json.dumps(key)}: {value}" for key, value in (encoded or {}).items())
    return text[:-1] + extra + "}"


def decode_state(text: str) -> dict:
    try:
        state = json.loads(text)
    except (ValueError, RecursionError) as e:  # not JSON, or an integer too long to read
        raise CorruptState(f"not JSON: {e}", "malformed") from e
    if not isinstance(state, dict):
        raise CorruptState("not a JSON object", "malformed")
    if state.pop("version", None) != STATE_VERSION:
        raise CorruptState(f"not a version {STATE_VERSION} supervisor state", "version")
    return state


def digest(text: str | None) -> str | None:
    return None if text is None else hashlib.blake2b(text.encode(), digest_size=16).hexdigest()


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
        return path.read_bytes().decode()
    except FileNotFoundError:
        return None
    except OSError as e:
        raise CorruptState(str(e), "unreadable") from e
    except UnicodeDecodeError as e:
        raise CorruptState(f"not text: {e}", "malformed") from e


@dataclass
class Rejected:
    path: Path
    error: CorruptState
    moved_to: Path | None


@dataclass(eq=False)
class Saved:
    path: Path
    state: dict
    base: str | None = None  # a recent file's: the digest of the durable file it extends
    seq: int = 0  # a recent file's


class StateFiles:
    def __init__(self, state_dir: Path):
        self.dir = Path(state_dir)
        self.base: str | None = None  # digest of the durable file that recent saves extend; set by load()
        self.seq = 0  # of the last recent save
        self.rejected: list[Rejected] = []  # the files the last load moved aside

    def save(self, state: dict, encoded: dict[str, str] | None = None, durable: bool = True) -> None:
        if durable:
            text = encode_state(state, encoded)
            replace_file(state_path(self.dir), text)
            self.base = digest(text)
        else:
            self.seq += 1
            text = encode_state({"base": self.base, "seq": self.seq, **state}, encoded)
            write_fresh(recent_paths(self.dir)[self.seq % len(RECENT_FILES)], text)

    def load(self, restore: Callable[[dict], Any] = dict) -> Any:
        """What ``restore`` makes of the newest saved state it accepts (it raises CorruptState to refuse
        one), None when there is none."""
        self.rejected = []
        durable, text = self._durable()
        recent = self._recent()
        self.seq = max((r.seq for r in recent), default=0)
        self.base = digest(text)
        extending = [r for r in recent if durable is not None and r.base == self.base]
        older = [r for r in recent if r not in extending]
        for saved in [*extending, *([durable] if durable else []), *older]:
            try:
                return restore(saved.state)
            except CorruptState as e:
                self._reject(saved.path, e)
                if saved is durable:
                    self.base = None  # recent saves from now on extend no durable file
        return None

    def _durable(self) -> tuple[Saved | None, str | None]:
        """The durable file and its text, when it reads back whole."""
        path = state_path(self.dir)
        try:
            text = read_text(path)
            return (None, None) if text is None else (Saved(path, decode_state(text)), text)
        except CorruptState as e:
            self._reject(path, e)
            return None, None

    def _recent(self) -> list[Saved]:
        """The recent files that read back whole, newest first."""
        found = []
        for path in recent_paths(self.dir):
            try:
                text = read_text(path)
                if text is not None:
                    found.append(_recent_state(path, decode_state(text)))
            except CorruptState as e:
                self._reject(path, e)
        return sorted(found, key=lambda r: r.seq, reverse=True)

    def _reject(self, path: Path, error: CorruptState) -> None:
        self.rejected.append(Rejected(path, error, move_aside(path)))


def _recent_state(path: Path, state: dict) -> Saved:
    """A recent file's state, without the digest and sequence number it carries besides."""
    if "base" not in state or not isinstance(state["base"], str | None) or type(state.get("seq")) is not int:
        raise CorruptState("a recent state without the digest it extends and its sequence number")
    return Saved(path, state, state.pop("base"), state.pop("seq"))


def save_state(state_dir: Path, state: dict, encoded: dict[str, str] | None = None) -> None:
    StateFiles(state_dir).save(state, encoded, durable=True)


def load_state(state_dir: Path) -> dict | None:
    return StateFiles(state_dir).load()


JOURNAL_FILE = "supervisor.explored.bin"
_RECORD = np.dtype("<i4")  # x, y, z voxel indices


class ExploredJournal:
    """Every voxel the mission explored, appended (3 x int32) as it is found, without fsync: a killed
    process loses none of what its last state file had not saved yet (the file is written at most every
    ``persist_period_s``). Bounded by the explored set itself (12 bytes a voxel); a torn last record is
    left out on reading; a new mission clears it."""

    def __init__(self, state_dir: Path):
        self.path = Path(state_dir) / JOURNAL_FILE
        self._file = None

    def append(self, voxels: np.ndarray) -> None:
        if self._file is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "ab")
        self._file.write(np.ascontiguousarray(voxels, dtype=_RECORD).tobytes())
        self._file.flush()

    def read(self) -> np.ndarray:
        try:
            data = self.path.read_bytes()
        except FileNotFoundError:
            return np.zeros((0, 3), dtype=np.int32)
        n = len(data) // (3 * _RECORD.itemsize)
        return np.frombuffer(data, dtype=_RECORD, count=3 * n).reshape(n, 3).astype(np.int32)

    def clear(self) -> None:
        self.close()
        self.path.unlink(missing_ok=True)

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
