"""The simulator's state at each step's end, so a simulator killed mid-mission goes on where it was.

Two files in the state folder: ``sim.state.pkl``, everything a step changes but what only grows,
replaced whole after each step; and ``sim.journal``, appended after each step with its new trajectory
rows and newly explored voxels. The state file names the journal's length and checksum at its step,
so a journal written past it (a kill between the two writes) is cut back and the two always agree;
the state file carries its own checksum, so a flipped bit is a rejected file, not a wrong world. Not saved: the
world, the configuration, the sensors' ray tables and the navigation grid's edge tables, which a
restarted simulator builds from its configuration. Unpickling takes the simulator's own classes and
numpy's, nothing that can run code: a file in the folder cannot do more than fail to restore.
"""

from __future__ import annotations

import io
import os
import pickle
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydantic import BaseModel

from schemas.classes import CLASS_ID, CLASSES
from sge.state_files import CorruptState
from sim_bridge.sim import Simulator

STATE_FILE, JOURNAL_FILE = "sim.state.pkl", "sim.journal"
VERSION = 1
HEADER = struct.Struct("<8sI")  # magic, CRC-32 of what follows
MAGIC = b"SGESIM01"
NOT_SAVED = ("config", "world", "lidar", "camera")  # built again from the configuration
# numpy's picklers of arrays, scalars, dtypes and generators; every class of these packages
NUMPY = {("numpy._core.multiarray", "_reconstruct"), ("numpy._core.multiarray", "scalar"), ("numpy", "ndarray"),
         ("numpy", "dtype"), ("numpy.random._pickle", "__generator_ctor"),
         ("numpy.random._pickle", "__bit_generator_ctor"), ("numpy.random._pcg64", "PCG64"),
         ("numpy._core.numeric", "_frombuffer"), ("numpy.random.bit_generator", "SeedSequence"),
         ("numpy.random.bit_generator", "__pyx_unpickle_SeedSequence")}
PACKAGES = ("sim_bridge.", "schemas.")
BUILTINS = {("collections", "deque"), ("builtins", "set"), ("builtins", "frozenset")}


@dataclass(frozen=True)
class Resumed:
    time: float
    steps: int


class StepState:
    """Saves a simulator after each step and puts a fresh one back where the last saved step left it."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.state_path, self.journal_path = self.folder / STATE_FILE, self.folder / JOURNAL_FILE
        self._rows = 0  # trajectory rows already in the journal
        self._crc = 0  # CRC-32 of the journal's bytes

    def save(self, sim: Simulator) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        cells, keys = sim.metrics.voxels.take_added()
        rows = sim.metrics.trajectory[self._rows:]
        record = io.BytesIO()
        for array in (_rows(rows), cells, keys):
            np.save(record, array, allow_pickle=False)
        with open(self.journal_path, "ab") as journal:
            journal.write(record.getbuffer())
            length = journal.tell()
        self._rows += len(rows)
        self._crc = zlib.crc32(record.getbuffer(), self._crc)
        saved = {"version": VERSION, "world": sim.world.name, "seed": sim.config.seed, "journal": length,
                 "journal_crc": self._crc, "camera_noise": sim.camera.noise_drawn_from(),
                 "sim": {k: v for k, v in vars(sim).items() if k not in NOT_SAVED}}
        body = io.BytesIO()
        body.write(bytes(HEADER.size))
        _Pickler(body, _fixed(sim)).dump(saved)
        HEADER.pack_into(body.getbuffer(), 0, MAGIC, zlib.crc32(body.getbuffer()[HEADER.size:]))
        tmp = self.state_path.with_name(STATE_FILE + ".tmp")
        tmp.write_bytes(body.getbuffer())
        os.replace(tmp, self.state_path)  # not fsynced: a step's state is replaced ten times a second

    def restore(self, sim: Simulator) -> Resumed | None:
        """Put ``sim`` (just built from its configuration) where the saved one was; None when nothing is
        saved for its world and seed (a new journal is begun). CorruptState on files that do not restore
        (``sim`` is then as it was built)."""
        try:
            data = self.state_path.read_bytes()
        except FileNotFoundError:
            data = None
        except OSError as e:
            raise CorruptState(f"unreadable: {e}", "unreadable") from e
        fixed = _fixed(sim)
        saved = None if data is None else _load(data, fixed)
        if saved is None or (saved.get("world"), saved.get("seed")) != (sim.world.name, sim.config.seed):
            self.journal_path.unlink(missing_ok=True)  # none, or another mission's
            return None
        state = saved.get("sim")
        grid = fixed["voxels.grid"]
        rows, cells, keys = self._journal(saved.get("journal"), saved.get("journal_crc"), 0 if grid is None else grid.size)
        try:
            _check(sim, state)
            sim.camera.restore_noise(state["camera_rng"], saved.get("camera_noise"))
        except (AttributeError, TypeError, ValueError, KeyError) as e:
            raise CorruptState(f"not a simulator state: {e!r}") from e
        vars(sim).update(state)
        sim.metrics.trajectory[:] = [(*row[:6].tolist(), CLASSES[int(row[6])]) for row in rows]
        sim.metrics.voxels.put(cells, keys)
        self._rows, self._crc = len(rows), saved["journal_crc"]
        return Resumed(sim.time, sim.steps)

    def _journal(self, length, crc, grid_size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The journal's records up to ``length`` (what is past it is cut): rows, grid cells, voxel keys."""
        if not isinstance(length, int) or length < 0 or not isinstance(crc, int):
            raise CorruptState(f"journal length {length!r} or checksum {crc!r} is not a count")
        parts: list[list[np.ndarray]] = [[np.zeros((0, 7))], [np.zeros(0, np.int64)], [np.zeros(0, np.int64)]]
        try:
            if length:
                with open(self.journal_path, "r+b") as journal:
                    if os.fstat(journal.fileno()).st_size < length:
                        raise CorruptState(f"the journal is shorter than the {length} bytes its state names")
                    journal.truncate(length)
                    data = journal.read()
                if zlib.crc32(data) != crc:
                    raise CorruptState("the journal's checksum is not the one its state names", "checksum")
                records = io.BytesIO(data)
                while records.tell() < length:
                    for part in parts:
                        part.append(np.load(records, allow_pickle=False))
        except (OSError, ValueError, EOFError) as e:
            raise CorruptState(f"journal unreadable: {e}", "malformed") from e
        try:
            rows, cells, keys = (np.concatenate(part) for part in parts)
        except ValueError as e:
            raise CorruptState(f"journal records of the wrong shapes: {e}", "malformed") from e
        if rows.ndim != 2 or rows.shape[1] != 7 or not np.isfinite(rows).all():
            raise CorruptState(f"journal rows of shape {rows.shape} are not finite (t, x, y, z, yaw, v, class)")
        if not ((rows[:, 6] >= 0) & (rows[:, 6] < len(CLASSES))).all():
            raise CorruptState("journal rows name classes that do not exist")
        if cells.size and (cells.min() < 0 or cells.max() >= grid_size):
            raise CorruptState("journal voxels fall outside the world's grid")
        return rows, cells.astype(np.int64), keys.astype(np.int64)


def _load(data: bytes, fixed: dict[str, object]) -> dict:
    if len(data) < HEADER.size:
        raise CorruptState(f"{len(data)} bytes: not a simulator state", "malformed")
    magic, crc = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise CorruptState("not a simulator state (no SGE header)", "malformed")
    if zlib.crc32(memoryview(data)[HEADER.size:]) != crc:
        raise CorruptState("its checksum does not match: damaged", "checksum")
    try:
        saved = _Unpickler(io.BytesIO(memoryview(data)[HEADER.size:]), fixed).load()
    except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError, KeyError, TypeError,
            ValueError, MemoryError) as e:
        raise CorruptState(f"not a simulator state: {e!r}", "malformed") from e
    if not isinstance(saved, dict) or saved.get("version") != VERSION:
        raise CorruptState(f"not a version {VERSION} simulator state", "version")
    return saved


def _rows(trajectory: list[tuple]) -> np.ndarray:
    return np.array([(*row[:6], CLASS_ID[row[6]]) for row in trajectory], float).reshape(-1, 7)


def _check(sim: Simulator, state) -> None:
    """What a restored simulator computes with is there and finite, and of this configuration's sizes."""
    expected = {k for k in vars(sim) if k not in NOT_SAVED}
    if not isinstance(state, dict) or set(state) != expected:
        got = sorted(state) if isinstance(state, dict) else type(state).__name__
        raise CorruptState(f"simulator fields {got} are not {sorted(expected)}")
    for name, value in state.items():
        if type(value) is not type(getattr(sim, name)):
            raise CorruptState(f"{name} is a {type(value).__name__}, not a {type(getattr(sim, name)).__name__}")
    st, grid = state["vehicle"].state, state["nav"].grid
    numbers = [state["time"], st.x, st.y, st.z, st.yaw, st.v, *state["odom_T_world"].ravel()]
    if not np.isfinite(numbers).all() or state["time"] < 0 or state["steps"] < 0:
        raise CorruptState(f"time {state['time']!r} or vehicle state {st} is not finite")
    if getattr(grid, "zmin", None) is None or grid.zmin.shape != sim.nav.grid.zmin.shape:
        raise CorruptState("the navigation grid is not of this configuration's size")


def _fixed(sim: Simulator) -> dict[str, object]:
    """What is not saved but referenced from what is, by name: the fresh simulator's own objects."""
    grid, voxels = sim.nav.grid, sim.metrics.voxels
    fixed = {"world": sim.world, "config": sim.config, "voxels.grid": voxels.grid, "voxels.keys": voxels.keys,
             "trajectory": sim.metrics.trajectory, "grid._indptr": grid._indptr, "grid._indices": grid._indices,
             "grid._rows": grid._rows, "grid._lengths": grid._lengths}
    fixed.update({f"config.{name}": value for name, value in sim.config if isinstance(value, BaseModel)})
    return fixed


class _Pickler(pickle.Pickler):
    def __init__(self, file, fixed: dict[str, object]):
        super().__init__(file, protocol=5)
        self._ids = {id(value): name for name, value in fixed.items() if value is not None}

    def persistent_id(self, obj):
        return self._ids.get(id(obj))


class _Unpickler(pickle.Unpickler):
    def __init__(self, file, fixed: dict[str, object]):
        super().__init__(file)
        self._fixed = fixed

    def persistent_load(self, pid):
        if pid not in self._fixed:
            raise pickle.UnpicklingError(f"unknown reference {pid!r}")
        return self._fixed[pid]

    def find_class(self, module: str, name: str):
        if (module, name) in NUMPY | BUILTINS:
            return super().find_class(module, name)
        if module.startswith(PACKAGES):
            found = super().find_class(module, name)
            if isinstance(found, type):
                return found
        raise pickle.UnpicklingError(f"{module}.{name} is not part of a simulator's state")
