"""The sampler's one piece of state: where its seeded RNG is. Saved after each frame it draws from, so a
sampler restarted mid-mission draws what the one it replaces would have (not the seed's first draws)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from sge.state_files import CorruptState, replace_file

STATE_FILE = "sampler.rng.json"
VERSION = 1


def save_rng(rng: np.random.Generator, seed: int, frames: int, folder: Path) -> None:
    state = {"version": VERSION, "seed": seed, "frames": frames, "rng": rng.bit_generator.state}
    replace_file(folder / STATE_FILE, json.dumps(state), fsync=False)  # a frame's draw: cheap, not precious


def load_rng(rng: np.random.Generator, seed: int, folder: Path) -> int | None:
    """Put ``rng`` where the saved one was; the frames it had drawn for, or None when nothing is saved
    for this seed. CorruptState on a file that does not restore."""
    path = folder / STATE_FILE
    try:
        state = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CorruptState(f"unreadable: {e}", "malformed") from e
    if not isinstance(state, dict) or state.get("version") != VERSION:
        raise CorruptState(f"not a version {VERSION} sampler state", "version")
    saved_seed, frames = state.get("seed"), state.get("frames")
    if not is_count(saved_seed) or not is_count(frames):
        raise CorruptState(f"seed {saved_seed!r} and frames {frames!r} are not both counts")
    if saved_seed != seed:
        return None  # another mission's (or a reconfigured seed's)
    try:
        rng.bit_generator.state = state["rng"]
    except (KeyError, TypeError, ValueError, OverflowError) as e:
        raise CorruptState(f"not a {type(rng.bit_generator).__name__} state: {e!r}") from e
    return frames


def is_count(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0
