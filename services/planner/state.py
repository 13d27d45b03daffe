"""The planner's state on disk: goal list, next id, explored voxels, taboo list, last order.

Written atomically (temporary file + ``os.replace``) so a crash mid-write leaves the previous state.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from schemas.regions import ExploredVoxels, TabooRegions
from services.planner.core import Planner
from services.planner.goal_list import Waypoint

VERSION = 1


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
    """Restore ``planner`` from ``path``; returns the saved ``extra``. Raises ValueError on a bad file."""
    try:
        with np.load(Path(path), allow_pickle=False) as data:
            meta = json.loads(str(data["meta"]))
            arrays = {k: data[k] for k in data.files if k != "meta"}
    except (OSError, KeyError, ValueError, json.JSONDecodeError) as e:
        raise ValueError(f"{path}: unreadable planner state: {e}") from e
    if meta.get("version") != VERSION:
        raise ValueError(f"{path}: state version {meta.get('version')}, expected {VERSION}")
    try:  # the regions first: a bad file fails before the planner is touched
        explored = ExploredVoxels(meta["voxel_size"], arrays["explored"])
        taboo = TabooRegions(arrays["taboo_centres"], arrays["taboo_half_sizes"], arrays["taboo_expires"])
    except (KeyError, ValueError) as e:
        raise ValueError(f"{path}: bad regions in planner state: {e}") from e
    for i, point, stamp, u in zip(arrays["ids"], arrays["points"], arrays["stamps"], arrays["utility"], strict=True):
        planner.goals.restore(Waypoint(int(i), point.copy(), float(stamp), float(u)))
    planner.goals.next_id = max(planner.goals.next_id, int(meta["next_id"]))
    planner.explored, planner.taboo = explored, taboo
    planner.now = float(meta["now"])
    planner.home = None if meta["home"] is None else np.array(meta["home"])
    if meta["robot"] is not None:
        home = planner.home
        planner.set_robot(np.array(meta["robot"]))
        planner.home = home
    planner.order = [int(i) for i in meta["order"] if int(i) in planner.goals]
    return meta["extra"]
