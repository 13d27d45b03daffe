"""The sampler's one piece of state: where its seeded RNG is. Saved after each frame it draws from, so a
sampler restarted mid-mission draws what the one it replaces would have (not the seed's first draws).
The state before that frame is kept too, with the frame's stamp: a sampler killed after drawing but
before the frame's step was done is handed the same frame again, and draws it as the first one did."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sge.state_files import CorruptState, replace_file

STATE_FILE = "sampler.rng.json"
VERSION = 1


@dataclass(frozen=True)
class Restored:
    frames: int  # frames drawn for this mission
    last_stamp: float | None  # the last one's stamp, and the RNG's state before it
    before_last: dict | None


def save_rng(rng: np.random.Generator, seed: int, frames: int, folder: Path, stamp: float, before: dict) -> None:
    state = {"version": VERSION, "seed": seed, "frames": frames, "rng": rng.bit_generator.state,
             "last_stamp": stamp, "before_last": before}
    replace_file(folder / STATE_FILE, json.dumps(state), fsync=False)  # a frame's draw: cheap, not precious


def load_rng(rng: np.random.Generator, seed: int, folder: Path) -> Restored | None:
    """Put ``rng`` where the saved one was; None when nothing is saved for this seed. CorruptState on a
    file that does not restore."""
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
    stamp, before = state.get("last_stamp"), state.get("before_last")
    try:
        if before is not None:
            type(rng.bit_generator)().state = before  # checked now, used only if that frame comes again
        rng.bit_generator.state = state["rng"]
    except (KeyError, TypeError, ValueError, OverflowError) as e:
        raise CorruptState(f"not a {type(rng.bit_generator).__name__} state: {e!r}") from e
    if before is not None and not (isinstance(stamp, (int, float)) and np.isfinite(stamp)):
        raise CorruptState(f"last frame's stamp {stamp!r} is not a number")
    return Restored(frames, stamp, before)


def is_count(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0
