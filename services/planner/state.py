"""The planner's state on disk: goal list, next id, explored voxels, taboo list, last order.

Written atomically (temporary file + ``os.replace``) so a crash mid-write leaves the previous state.
Read back, every value is checked as a message's would be (type, shape, finite, points within
``MAX_COORDINATE``) before the planner is touched: a file that fails raises CorruptState saying what
is wrong, and the planner stays as it was.
"""

from __future__ import annotations

import io
import json
import os
from dataclasses import dataclass
from pathlib import Path
from reprlib import repr as show
from typing import Any

import numpy as np

from schemas.base import MAX_COORDINATE, MAX_STAMP
from schemas.regions import ExploredVoxels, TabooRegions
from services.planner.core import Planner
from services.planner.goal_list import Waypoint
from sge.state_files import CorruptState

VERSION = 1
META = ("next_id", "now", "voxel_size", "robot", "home", "order", "extra")
ARRAYS = ("ids", "points", "stamps", "utility", "explored", "taboo_centres", "taboo_half_sizes", "taboo_expires")


@dataclass
class Saved:
    """A state file's contents, checked."""

    waypoints: list[Waypoint]
    next_id: int
    now: float
    robot: np.ndarray | None
    home: np.ndarray | None
    explored: ExploredVoxels
    taboo: TabooRegions
    order: list[int]
    extra: dict


def save_state(planner: Planner, path: Path, extra: dict | None = None) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    waypoints = planner.goals.waypoints()
    meta = {
        "version": VERSION,
        "next_id": planner.goals.next_id,
        "now": planner.now,
        "voxel_size": planner.explored.voxel_size,
        "robot": None if planner.robot is None else planner.robot.tolist(),
        "home": None if planner.home is None else planner.home.tolist(),
        "order": planner.order,
        "extra": extra or {},
    }
    arrays = {
        "ids": np.array([w.id for w in waypoints], dtype=np.int64),
        "points": np.array([w.point for w in waypoints], dtype=float).reshape(-1, 3),
        "stamps": np.array([w.stamp for w in waypoints], dtype=float),
        "utility": np.array([w.utility for w in waypoints], dtype=float),
        "explored": planner.explored.keys(),
        "taboo_centres": planner.taboo.centres,
        "taboo_half_sizes": planner.taboo.half_sizes,
        "taboo_expires": planner.taboo.expires,
    }
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps(meta)), **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_state(planner: Planner, path: Path) -> dict:
    """Restore ``planner`` from ``path``; returns the saved ``extra``. CorruptState on a bad file."""
    path = Path(path)
    saved = _checked(*_read(path))
    for waypoint in saved.waypoints:
        planner.goals.restore(waypoint)
    planner.goals.next_id = max(planner.goals.next_id, saved.next_id)
    planner.explored, planner.taboo = saved.explored, saved.taboo
    planner.now = saved.now
    planner.home = saved.home
    if saved.robot is not None:
        planner.set_robot(saved.robot)
        planner.home = saved.home
    planner.order = [i for i in saved.order if i in planner.goals]
    return saved.extra


def _read(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    try:
        blob = path.read_bytes()
    except OSError as e:
        raise CorruptState(str(e), "unreadable") from e
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except Exception as e:  # the zip and npy readers fail in many ways on damaged bytes
        raise CorruptState(f"not a planner state file: {type(e).__name__}: {e}", "malformed") from e
    meta = arrays.pop("meta", None)
    try:
        meta = json.loads(str(meta)) if meta is not None and meta.dtype.kind == "U" and meta.ndim == 0 else None
    except (ValueError, RecursionError) as e:  # not JSON, or an integer too long to read
        raise CorruptState(f"its meta data is not JSON: {e}", "malformed") from e
    if not isinstance(meta, dict):
        raise CorruptState("no meta data object", "malformed")
    if meta.get("version") != VERSION:
        raise CorruptState(f"state version {show(meta.get('version'))}, expected {VERSION}", "version")
    missing = [name for name in META if name not in meta] + [name for name in ARRAYS if name not in arrays]
    if missing:
        raise CorruptState(f"lacks {', '.join(missing)}")
    return meta, arrays


def _checked(meta: dict, arrays: dict[str, np.ndarray]) -> Saved:
    ids = _array(arrays, "ids", "i", (None,))
    n = len(ids)
    if (ids < 0).any() or len(np.unique(ids)) != n:
        raise CorruptState("waypoint ids are negative or repeated")
    points = _array(arrays, "points", "f", (n, 3), MAX_COORDINATE)
    stamps, utility = _array(arrays, "stamps", "f", (n,)), _array(arrays, "utility", "f", (n,))
    keys = _array(arrays, "explored", "i", (None,))
    if (keys < 0).any():
        raise CorruptState("a negative explored voxel key")  # packing never makes one
    centres = _array(arrays, "taboo_centres", "f", (None, 3), MAX_COORDINATE)
    half_sizes = _array(arrays, "taboo_half_sizes", "f", (len(centres),), MAX_COORDINATE)
    expires = _array(arrays, "taboo_expires", "f", (len(centres),))
    if (half_sizes < 0).any():
        raise CorruptState("a negative taboo half size")
    voxel_size = None if meta["voxel_size"] is None else _number(meta["voxel_size"], "voxel_size", positive=True)
    if len(keys) and voxel_size is None:
        raise CorruptState("explored voxels without a voxel size")
    order = [_integer(i, "order") for i in _list(meta["order"], "order")]
    if len(set(order)) != len(order):
        raise CorruptState("a waypoint twice in the order")
    rows = zip(ids, points, stamps, utility, strict=True)
    return Saved(
        waypoints=[Waypoint(int(i), p.copy(), float(t), float(u)) for i, p, t, u in rows],
        next_id=_integer(meta["next_id"], "next_id"),
        now=_number(meta["now"], "now"),
        robot=_optional_point(meta["robot"], "robot"),
        home=_optional_point(meta["home"], "home"),
        explored=ExploredVoxels(voxel_size, keys),
        taboo=TabooRegions(centres, half_sizes, expires),
        order=order,
        extra=_checked_extra(meta["extra"]),
    )


def _checked_extra(extra: Any) -> dict:
    """What the node keeps there: its plan sequence number, where it last solved, the last plan's cost
    and solve time."""
    if not isinstance(extra, dict):
        raise CorruptState("extra is not an object")
    if "seq" in extra:
        _integer(extra["seq"], "seq")
    if "solved_at" in extra:
        _optional_point(extra["solved_at"], "solved_at")
    for name in ("plan_cost", "plan_solve_ms"):
        if name in extra and _number(extra[name], name) < 0:
            raise CorruptState(f"{name} is negative")
    return extra


def _array(arrays: dict[str, np.ndarray], name: str, kinds: str, shape: tuple[int | None, ...],
           bound: float = MAX_STAMP) -> np.ndarray:
    """The array of that kind and shape (None: any length), its numbers finite and within ``bound``."""
    a = arrays[name]
    fits = a.ndim == len(shape) and all(s in (None, n) for n, s in zip(a.shape, shape, strict=True))
    if a.dtype.kind not in kinds or not fits:
        raise CorruptState(f"{name}: a {a.dtype} array of shape {a.shape}")
    if a.dtype.kind == "f" and a.size and not np.abs(a).max() <= bound:  # NaN compares false
        raise CorruptState(f"{name}: a value not finite or beyond {bound:g}")
    return a


def _list(value: Any, name: str) -> list:
    if not isinstance(value, list):
        raise CorruptState(f"{name}: {show(value)} is not a list")
    return value


def _integer(value: Any, name: str) -> int:
    """Ids, counts and sequence numbers: none is negative."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**63:
        raise CorruptState(f"{name}: {show(value)} is not an integer in [0, 2^63)")
    return value


def _number(value: Any, name: str, bound: float = MAX_STAMP, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not abs(value) <= bound:
        raise CorruptState(f"{name}: {show(value)} is not a finite number within {bound:g}")
    if positive and value <= 0:
        raise CorruptState(f"{name}: {show(value)} is not positive")
    return float(value)


def _optional_point(value: Any, name: str) -> np.ndarray | None:
    if value is None:
        return None
    if len(_list(value, name)) != 3:
        raise CorruptState(f"{name}: {show(value)} is not a point [x, y, z]")
    return np.array([_number(v, name, MAX_COORDINATE) for v in value])
