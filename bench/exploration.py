"""``sge bench exploration``: the paper's tables, side by side with baselines.

Table I: every world x seeds x {sge, sge_uniform, frontier, nbv}; Table II: ablations on campus;
Table III: forest_trail with a 1200 s budget, trail share of the path. Mean ± std over seeds.
``--transport memory`` (the default) runs each mission in one process on the in-memory bus with
virtual time; ``--transport zenoh`` runs it as ``sge run`` does, every service its own process,
lock-stepped; both land in one results.json, a row per transport.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import subprocess
import sys
from pathlib import Path

import numpy as np

from app.mission.config import MissionConfig
from app.mission.report import COVERAGE_MARKS
from app.preflight import natural

WORLDS = ("campus", "forest_trail", "mine", "indoor")
TABLE1_PLANNERS = ("sge", "sge_uniform", "frontier", "nbv")
TABLE2 = ((), ("no_taboo",), ("no_relocation",), ("no_ca",), ("no_cb",), ("no_cd",))
TABLE3 = (("sge", ("trail_interest",)), ("sge", ()), ("frontier", ()), ("nbv", ()))
MARKS = " / ".join(f"{m} %" for m in COVERAGE_MARKS)


def _run(job: dict) -> dict:
    from app.mission.memory import run_in_memory
    from app.mission.report import summary

    job = dict(job)
    if job.pop("transport", "memory") == "zenoh":
        return _run_over_zenoh(MissionConfig(**job))
    mission = MissionConfig(**job)
    return {**summary(mission, run_in_memory(mission)), "transport": "memory"}


def _run_over_zenoh(mission: MissionConfig) -> dict:
    """``sge run`` in a child process; its metrics.json is the result."""
    argv = [sys.executable, "-m", "app.cli", "run", "--world", mission.world, "--seed", str(mission.seed),
            "--planner", mission.planner, "--budget", str(mission.budget_s), "--rtf", str(mission.real_time_factor),
            "--profile", mission.profile, "--results", str(mission.results_dir), "--lockstep", mission.lockstep,
            "--segmentation", mission.segmentation]
    argv += [a for name in mission.ablations for a in ("--ablation", name)]
    done = subprocess.run(argv, capture_output=True, text=True)
    metrics = Path(mission.results_dir) / "metrics.json"
    if done.returncode != 0 or not metrics.is_file():
        raise RuntimeError(f"sge run failed ({done.returncode}): {done.stderr[-2000:]}")
    return json.loads(metrics.read_text())


def _busy(stop) -> None:
    while not stop.is_set():
        pass


def seed_count(text: str) -> int:
    count = natural(text)
    if count < 1:
        raise argparse.ArgumentTypeError("is how many seeds (0, 1, ...) to run: at least 1")
    return count


def jobs_for(tables: list[str], worlds, seeds: int, budget: float, out: Path, profile: str = "fast",
             planners=TABLE1_PLANNERS, transport: str = "memory", rtf: float = 8.0,
             segmentation: str = "oracle") -> list[dict]:
    jobs = []

    def add(world, planner, ablations=(), budget_s=budget):
        if planner not in planners:
            return
        for seed in range(seeds):
            label = "+".join([planner, *ablations])
            suffix = ("-zenoh" if transport == "zenoh" else "") + ("-model" if segmentation == "model" else "")
            run_dir = out / "runs" / f"{world}-{label}-{seed}{suffix}"
            jobs.append(dict(world=world, seed=seed, planner=planner, ablations=list(ablations), budget_s=budget_s,
                             profile=profile, results_dir=str(run_dir), transport=transport, real_time_factor=rtf,
                             segmentation=segmentation))

    if "I" in tables:
        for world in worlds:
            for planner in TABLE1_PLANNERS:
                add(world, planner, budget_s=1200.0 if world == "forest_trail" else budget)
    if "II" in tables:
        for ablations in TABLE2[1:] if "I" in tables and "campus" in worlds else TABLE2:
            add("campus", "sge", ablations)
    if "III" in tables:
        for planner, ablations in TABLE3:
            if "I" in tables and "forest_trail" in worlds and not ablations:
                continue  # Table I already runs forest_trail with the 1200 s budget
            add("forest_trail", planner, ablations, 1200.0)
    return jobs


def _key(r: dict) -> tuple:
    """One mission: world, planner label (with its ablations), seed, budget, transport, labels."""
    return (r["world"], r["planner"], r["seed"], r["budget_s"], r.get("transport", "memory"),
            r.get("segmentation", "oracle"))


def _job_key(job: dict) -> tuple:
    return (job["world"], "+".join([job["planner"], *job["ablations"]]), job["seed"], job["budget_s"],
            job.get("transport", "memory"), job.get("segmentation", "oracle"))


def merge_results(path: Path, new: list[dict]) -> list[dict]:
    """Add this invocation's runs to the ones already in ``path`` (a run is replaced by its rerun)."""
    old = json.loads(path.read_text()) if path.is_file() else []
    merged = {_key(r): r for r in old} | {_key(r): r for r in new}
    results = sorted(merged.values(), key=_key)
    path.write_text(json.dumps(results, indent=2))
    return results


EQUAL_TIME_S = "600"  # Table I also compares the volume every planner had explored by then


def _volume_at_equal_time(r: dict) -> float:
    return r.get("volume_at", {}).get(EQUAL_TIME_S, np.nan)


def _stat(rows: list[dict], key, digits: int = 0) -> str:
    """Mean ± std of a result key (or of a function of a result) over the rows."""
    v = np.array([key(r) if callable(key) else r.get(key, np.nan) for r in rows], float)
    return f"{v.mean():.{digits}f} ± {v.std():.{digits}f}"


def _to_coverage(rows: list[dict], what: str) -> str:
    """Mean sim time or distance to each coverage mark over the runs that reached it ("n/N" where
    not all did, "—" where none did)."""
    cells = []
    for mark in COVERAGE_MARKS:
        v = [r["to_coverage"][str(mark)][what] for r in rows if (r.get("to_coverage") or {}).get(str(mark))]
        cell = f"{np.mean(v):.0f}" if v else "—"
        cells.append(cell if len(v) in (0, len(rows)) else f"{cell} ({len(v)}/{len(rows)})")
    return " / ".join(cells)


def plot_tables(path: Path, results: list[dict]) -> None:
    """Explored volume, mean ± std over seeds, oracle labels: one panel per world (Table I) and the
    ablations (Table II)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups: dict[tuple, list[float]] = {}
    for r in results:
        if r.get("segmentation", "oracle") == "oracle":
            groups.setdefault((r["world"], r["planner"]), []).append(r["explored_volume"])
    panels = [(w, [p for p in TABLE1_PLANNERS if (w, p) in groups]) for w in WORLDS]
    panels.append(("campus ablations", sorted(p for w, p in groups if w == "campus" and p.startswith("sge+"))))
    panels = [(title, names) for title, names in panels if names]
    fig, axes = plt.subplots(1, len(panels), figsize=(3.2 * len(panels), 3.4), squeeze=False)
    for ax, (title, names) in zip(axes[0], panels, strict=True):
        world = title.split()[0]
        names = (["sge"] if "ablations" in title else []) + names
        values = [np.asarray(groups[(world, n)]) for n in names]
        ax.bar(range(len(names)), [v.mean() for v in values], yerr=[v.std() for v in values], capsize=3)
        ax.set_xticks(range(len(names)), [n.replace("sge+", "") for n in names], rotation=45, ha="right")
        ax.set_title(title)
        ax.set_ylabel("explored volume (m³)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def tables_markdown(results: list[dict], command: str) -> str:
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        if r.get("transport", "memory") == "memory":  # Tables II and III: the in-memory runs
            groups.setdefault((r["world"], r["planner"], r.get("segmentation", "oracle")), []).append(r)
    by_budget: dict[tuple, list[dict]] = {}
    for r in results:
        by_budget.setdefault((r["world"], r["planner"], r["budget_s"], r.get("transport", "memory"),
                              r.get("segmentation", "oracle")), []).append(r)
    lines = [f"Command: `{command}` (runs accumulate in results.json) — mean ± std over the seeds run (n), "
             "ground-truth pose; labels oracle: the simulator's, model: the trained network's; transport "
             "memory: in-memory bus, virtual time; zenoh: every service its own process, lock-stepped.", ""]
    lines += ["### Table I analogue — exploration per world and planner", "",
              f"| world | planner | labels | budget (s) | transport | n | volume (m³) | at {EQUAL_TIME_S} s (m³) | coverage (%) "
              f"| distance (m) | m³/m | turning (rad) | goals behind | to {MARKS} (s) | to {MARKS} (m) | time (s) | stuck | complete |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for (world, planner, budget, transport, labels), rows in sorted(by_budget.items()):
        if "+" not in planner:
            lines.append(f"| {world} | {planner} | {labels} | {budget:.0f} | {transport} | {len(rows)} | {_stat(rows, 'explored_volume')} | "
                         f"{_stat(rows, _volume_at_equal_time)} | {_stat(rows, 'coverage', 1)} | {_stat(rows, 'distance')} | "
                         f"{_stat(rows, 'volume_per_distance', 1)} | {_stat(rows, 'turning')} | {_stat(rows, 'goals_behind')} | "
                         f"{_to_coverage(rows, 'time')} | "
                         f"{_to_coverage(rows, 'distance')} | {_stat(rows, 'time')} | "
                         f"{_stat(rows, 'stuck_events')} | {sum(r['complete'] for r in rows)}/{len(rows)} |")
    lines += ["", "### Table II analogue — ablations on campus", "",
              f"| variant | n | volume (m³) | at {EQUAL_TIME_S} s (m³) | distance (m) | m³/m | to {MARKS} (s) | time (s) | complete |",
              "|---|---|---|---|---|---|---|---|---|"]
    for (world, planner, labels), rows in sorted(groups.items()):
        if world == "campus" and planner.split("+")[0] == "sge" and "trail_interest" not in planner and labels == "oracle":
            lines.append(f"| {planner} | {len(rows)} | {_stat(rows, 'explored_volume')} | {_stat(rows, _volume_at_equal_time)} | "
                         f"{_stat(rows, 'distance')} | {_stat(rows, 'volume_per_distance', 1)} | {_to_coverage(rows, 'time')} | "
                         f"{_stat(rows, 'time')} | {sum(r['complete'] for r in rows)}/{len(rows)} |")
    lines += ["", "### Table III analogue — forest_trail, 1200 s budget", "",
              "| planner | labels | n | volume (m³) | distance (m) | on trail (%) |", "|---|---|---|---|---|---|"]
    for (world, planner, labels), rows in sorted(groups.items()):
        if world == "forest_trail" and planner in {"+".join([p, *a]) for p, a in TABLE3}:
            trail = np.array([100 * r["class_share"].get("trail", 0.0) for r in rows])
            lines.append(f"| {planner} | {labels} | {len(rows)} | {_stat(rows, 'explored_volume')} | "
                         f"{_stat(rows, 'distance')} | {trail.mean():.1f} ± {trail.std():.1f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sge bench exploration")
    p.add_argument("--worlds", nargs="+", default=list(WORLDS))
    p.add_argument("--seeds", type=seed_count, default=5, help="how many seeds, from 0 (default 5)")
    p.add_argument("--budget", type=float, default=1800.0, help="sim seconds per run (Table III uses 1200)")
    p.add_argument("--tables", nargs="+", default=["I", "II", "III"])
    p.add_argument("--jobs", type=int, help="missions at once (default: 2 in memory, 1 over Zenoh)")
    p.add_argument("--transport", choices=["memory", "zenoh"], default="memory")
    p.add_argument("--rtf", type=float, default=8.0, help="zenoh: the simulator's real-time factor cap")
    p.add_argument("--load", type=int, default=0, help="busy processes beside the missions (a loaded machine)")
    p.add_argument("--planners", nargs="+", default=list(TABLE1_PLANNERS), choices=TABLE1_PLANNERS)
    p.add_argument("--profile", choices=["fast", "full"], default="fast", help="sensor profile (app.mission.variants)")
    p.add_argument("--segmentation", choices=["oracle", "model"], default="oracle",
                   help="labels from the simulator (oracle) or the trained network (model)")
    p.add_argument("--out", type=Path, default=Path("results/bench/exploration"))
    p.add_argument("--resume", action="store_true", help="skip missions already in OUT/results.json")
    args = p.parse_args(argv)
    jobs = jobs_for(args.tables, args.worlds, args.seeds, args.budget, args.out, args.profile, args.planners,
                    args.transport, args.rtf, args.segmentation)
    n_jobs = args.jobs or (1 if args.transport == "zenoh" else 2)
    jobs.sort(key=lambda j: j["seed"])  # every configuration once before any twice: partial sweeps stay useful
    args.out.mkdir(parents=True, exist_ok=True)
    results = merge_results(args.out / "results.json", [])  # what earlier invocations left, if no job runs
    if args.resume:
        done = {_key(r) for r in results}
        jobs = [j for j in jobs if _job_key(j) not in done]
    print(f"{len(jobs)} missions over {args.transport}, {n_jobs} at once, {args.load} busy process(es) beside them")
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    load = [ctx.Process(target=_busy, args=(stop,), daemon=True) for _ in range(args.load)]
    for proc in load:
        proc.start()
    try:
        with ctx.Pool(n_jobs) as pool:
            for job, result in zip(jobs, pool.imap(_run, jobs), strict=True):
                result["budget_s"] = job["budget_s"]
                results = merge_results(args.out / "results.json", [result])  # saved as each mission ends
                print(f"{result['world']:>13} {result['planner']:<22} {job['segmentation']:<6} seed {result['seed']} "
                      f"{result['transport']:>6}: "
                      f"{result['explored_volume']:8.0f} m³ {result['coverage']:5.1f} % {result['distance']:7.0f} m "
                      f"stuck {result['stuck_events']} {'complete' if result['complete'] else result['end_reason']}")
    finally:
        stop.set()
        for proc in load:
            proc.join()
    command = "sge bench exploration " + " ".join(argv)
    markdown = tables_markdown(results, command.strip())
    (args.out / "tables.md").write_text(markdown)
    plot_tables(args.out / "tables.png", results)
    print(markdown)
    return 0
