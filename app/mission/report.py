"""The results folder of a mission: metrics JSON, trajectory, explored volume over time, top-down map."""

from __future__ import annotations

import csv
import json
import logging
import zipfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from app.mission.config import MissionConfig  # noqa: E402
from app.mission.monitor import MissionRecord  # noqa: E402

log = logging.getLogger("sge.mission")


def summary(mission: MissionConfig, record: MissionRecord, extra: dict | None = None) -> dict:
    """Stable keys: explored_volume, coverage, distance, time, stuck_events (and more)."""
    m = record.metrics
    return {
        "world": mission.world,
        "seed": mission.seed,
        "planner": mission.label,
        "segmentation": mission.segmentation,
        "odometry": mission.odometry,
        "explored_volume": m.explored_volume,
        "explorable_volume": m.explorable_volume,
        "coverage": m.coverage,
        "distance": m.distance,
        "volume_per_distance": m.explored_volume / m.distance if m.distance > 0 else 0.0,
        "turning": m.turning,
        "time": m.time,
        "stuck_events": m.stuck_events,
        "goals": m.goals,
        "goals_behind": m.goals_behind,
        "collisions": m.collisions,
        "class_share": m.class_share,
        "complete": record.progress.complete,
        "end_reason": record.progress.reason or ("budget" if not record.progress.complete else ""),
        "sim_time": record.sim_time,
        "visited": record.progress.visited,
        "failed": record.progress.failed,
        "relocations": record.progress.relocations,
        "taboo_regions_total": len(record.taboo_seen),
        "plans": record.plans,
        "volume_at": volume_at(record, [c for c in CHECKPOINTS_S if c <= mission.budget_s]),
        "to_coverage": to_coverage(record, COVERAGE_MARKS),
        **(extra or {}),
    }


CHECKPOINTS_S = (300, 600, 900, 1200, 1500, 1800)  # for comparisons at equal time
COVERAGE_MARKS = (50, 90, 95)  # per cent of the explorable volume (end volumes saturate and hide differences)


def to_coverage(record: MissionRecord, marks) -> dict[str, dict[str, float] | None]:
    """Sim time and distance when the explored volume first reached each per cent of the explorable
    volume; None for a mark not reached (or with no explorable volume to measure against)."""
    explorable = record.metrics.explorable_volume
    series = np.array(record.metrics_series).reshape(-1, 3)
    out: dict[str, dict[str, float] | None] = {}
    for mark in marks:
        reached = np.flatnonzero(series[:, 1] >= mark / 100 * explorable) if explorable > 0 else []
        out[str(mark)] = None if not len(reached) else {"time": float(series[reached[0], 0]),
                                                        "distance": float(series[reached[0], 2])}
    return out


def volume_at(record: MissionRecord, times) -> dict[str, float]:
    """Explored volume at each sim time (a mission that ended earlier keeps its final volume)."""
    if not record.metrics_series:
        return {}
    t, volume = np.array([(s[0], s[1]) for s in record.metrics_series]).T
    return {str(c): float(volume[max(np.searchsorted(t, c, side="right") - 1, 0)]) for c in times}


def write_results(out: Path, mission: MissionConfig, record: MissionRecord, extra: dict | None = None) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    result = summary(mission, record, extra)
    (out / "metrics.json").write_text(json.dumps(result, indent=2))
    with open(out / "trajectory.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "x", "y", "z"])
        w.writerows(record.trajectory)
    plot_volume(out / "explored_volume.png", record, mission)
    plot_map(out / "map.png", record, mission, world_background(mission), simulator_explored(mission.sim_results_dir))
    return result


def simulator_explored(folder: Path):
    """What the explored volume counts, seen from above: (columns (M, 2), voxels per column, voxel size),
    from the simulator's results folder; None when it wrote none there or the file does not read."""
    from sim_bridge.metrics import EXPLORED_FILE

    path = folder / EXPLORED_FILE
    if not path.is_file():
        return None
    try:
        with np.load(path) as data:
            return data["columns"].reshape(-1, 2), data["counts"].ravel(), float(data["voxel"])
    except (OSError, EOFError, KeyError, ValueError, zipfile.BadZipFile) as error:
        log.warning("map.png without the simulator's explored voxels: %s does not read: %s", path, error)
        return None


def explored_raster(columns: np.ndarray, counts: np.ndarray, voxel: float):
    """Voxels per column on a grid (x by y) and its extent in metres (left, right, bottom, top)."""
    lo = columns.min(axis=0)
    grid = np.zeros(columns.max(axis=0) - lo + 1)
    grid[tuple((columns - lo).T)] = counts
    (x0, y0), (x1, y1) = lo * voxel, (lo + grid.shape) * voxel
    return grid, (x0, x1, y0, y1)


def world_background(mission: MissionConfig):
    """The world's classes seen from above, as the map's backdrop: (RGB image, extent)."""
    from sim_bridge.palette import palette_array
    from sim_bridge.view import floor_plan
    from sim_bridge.worlds import load_world
    from sim_bridge.worlds.topdown import top_down

    world = load_world(mission.world, mission.seed)
    raster = top_down(world, max_cells=250_000)
    image = palette_array()[floor_plan(world, raster).T]
    half = raster.resolution / 2
    return image, (raster.xs[0] - half, raster.xs[-1] + half, raster.ys[0] - half, raster.ys[-1] + half)


def plot_volume(path: Path, record: MissionRecord, mission: MissionConfig) -> None:
    fig, ax = plt.subplots(figsize=(6, 3.5))
    if record.metrics_series:
        t, v, _ = np.array(record.metrics_series).T
        ax.plot(t, v, color="tab:blue")
    if record.metrics.explorable_volume > 0:
        ax.axhline(record.metrics.explorable_volume, ls="--", color="grey", label="explorable")
        ax.legend(loc="lower right")
    ax.set(xlabel="sim time (s)", ylabel="explored volume (m³)", title=f"{mission.label} on {mission.world}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_map(path: Path, record: MissionRecord, mission: MissionConfig, background=None, explored=None) -> None:
    fig, ax = plt.subplots(figsize=(7, 7))
    if background is not None:
        image, extent = background
        ax.imshow(image, extent=extent, origin="lower", alpha=0.55)
    handles = []
    if explored is not None and len(explored[0]):
        grid, extent = explored_raster(*explored)
        ax.imshow(np.ma.masked_equal(grid.T, 0), extent=extent, origin="lower", cmap="Blues", vmin=0, alpha=0.7)
        handles.append(Patch(color=plt.get_cmap("Blues")(0.7), label="explored (the simulator's voxels)"))
    if record.explored:
        v = (np.array(sorted(record.explored), dtype=float) + 0.5) * record.explored_voxel
        ax.scatter(v[:, 0], v[:, 1], s=1, color="purple", alpha=0.3, label="supervisor's explored region")
    if record.graph is not None and len(record.graph.edges):
        nodes = record.graph.nodes
        ax.add_collection(LineCollection(nodes[record.graph.edges][:, :, :2], colors="orange", linewidths=0.6))
        ax.plot(nodes[:, 0], nodes[:, 1], ".", color="orange", ms=3, label="relocation graph")
    for cx, cy, _, h in record.taboo_seen.values():
        ax.add_patch(Rectangle((cx - h, cy - h), 2 * h, 2 * h, color="red", alpha=0.3))
    if record.trajectory:
        tr = np.array(record.trajectory)
        ax.plot(tr[:, 1], tr[:, 2], color="green", lw=1.2, label="trajectory")
        ax.plot(tr[0, 1], tr[0, 2], "k^", label="start")
    ax.set_aspect("equal")
    ax.set(xlabel="x (m)", ylabel="y (m)", title=map_title(record, mission))
    ax.legend(handles=ax.get_legend_handles_labels()[0] + handles, loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def map_title(record: MissionRecord, mission: MissionConfig) -> str:
    taboo = len(record.taboo_seen)
    regions = "no taboo regions" if taboo == 0 else f"{taboo} taboo region{'s' * (taboo > 1)} (red)"
    return f"{mission.label} on {Path(mission.world).name}: {record.metrics.coverage:.1f} % explored, {regions}"
