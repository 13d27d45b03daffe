"""``sge bench exploration``: the paper's tables, side by side with baselines, on the in-memory bus.

Table I: every world x seeds x {sge, sge_uniform, frontier}; Table II: ablations on campus;
Table III: forest_trail with a 1200 s budget, trail share of the path. Mean ± std over seeds.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
from pathlib import Path

import numpy as np

from sge.mission.config import MissionConfig

WORLDS = ("campus", "forest_trail", "mine", "indoor")
TABLE1_PLANNERS = ("sge", "sge_uniform", "frontier")
TABLE2 = ((), ("no_taboo",), ("no_relocation",), ("no_ca",), ("no_cb",), ("no_cd",))
TABLE3 = (("sge", ("trail_interest",)), ("sge", ()), ("frontier", ()))


def _run(job: dict) -> dict:
    from sge.mission.memory import run_in_memory
    from sge.mission.report import summary

    mission = MissionConfig(**job)
    record = run_in_memory(mission)
    return summary(mission, record)


def jobs_for(tables: list[str], worlds, seeds: int, budget: float, out: Path, profile: str = "fast") -> list[dict]:
    jobs = []

    def add(world, planner, ablations=(), budget_s=budget):
        for seed in range(seeds):
            label = "+".join([planner, *ablations])
            jobs.append(dict(world=world, seed=seed, planner=planner, ablations=list(ablations), budget_s=budget_s,
                             profile=profile, results_dir=str(out / "runs" / f"{world}-{label}-{seed}")))

    if "I" in tables:
        for world in worlds:
            for planner in TABLE1_PLANNERS:
                add(world, planner)
    if "II" in tables:
        for ablations in TABLE2[1:] if "I" in tables and "campus" in worlds else TABLE2:
            add("campus", "sge", ablations)
    if "III" in tables:
        for planner, ablations in TABLE3:
            if "I" in tables and "forest_trail" in worlds and not ablations and budget == 1200:
                continue
            add("forest_trail", planner, ablations, 1200.0)
    return jobs


def _stat(rows: list[dict], key: str) -> str:
    v = np.array([r[key] for r in rows], dtype=float)
    return f"{v.mean():.0f} ± {v.std():.0f}" if key != "coverage" else f"{v.mean():.1f} ± {v.std():.1f}"


def tables_markdown(results: list[dict], seeds: int, command: str) -> str:
    groups: dict[tuple, list[dict]] = {}
    for r in results:
        budget = "1200" if r.get("budget_s") == 1200.0 else ""
        groups.setdefault((r["world"], r["planner"], budget), []).append(r)
    lines = [f"Command: `{command}` — mean ± std over {seeds} seed(s), in-memory bus, oracle labels, ground-truth pose.", ""]
    lines += ["### Table I analogue — exploration per world and planner", "",
              "| world | planner | volume (m³) | coverage (%) | distance (m) | time (s) | stuck | complete |",
              "|---|---|---|---|---|---|---|---|"]
    for (world, planner, budget), rows in sorted(groups.items()):
        if "+" in planner or budget:
            continue
        done = sum(r["complete"] for r in rows)
        lines.append(f"| {world} | {planner} | {_stat(rows, 'explored_volume')} | {_stat(rows, 'coverage')} | "
                     f"{_stat(rows, 'distance')} | {_stat(rows, 'time')} | {_stat(rows, 'stuck_events')} | {done}/{len(rows)} |")
    lines += ["", "### Table II analogue — ablations on campus", "",
              "| variant | volume (m³) | distance (m) | time (s) | complete |", "|---|---|---|---|---|"]
    for (world, planner, budget), rows in sorted(groups.items()):
        if world == "campus" and planner.startswith("sge") and planner != "sge_uniform" and not budget:
            done = sum(r["complete"] for r in rows)
            lines.append(f"| {planner} | {_stat(rows, 'explored_volume')} | {_stat(rows, 'distance')} | "
                         f"{_stat(rows, 'time')} | {done}/{len(rows)} |")
    lines += ["", "### Table III analogue — forest_trail, 1200 s budget", "",
              "| planner | volume (m³) | distance (m) | on trail (%) |", "|---|---|---|---|"]
    for (world, planner, budget), rows in sorted(groups.items()):
        if world == "forest_trail" and budget:
            trail = np.array([100 * r["class_share"].get("trail", 0.0) for r in rows])
            lines.append(f"| {planner} | {_stat(rows, 'explored_volume')} | {_stat(rows, 'distance')} | "
                         f"{trail.mean():.1f} ± {trail.std():.1f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str]) -> int:
    p = argparse.ArgumentParser(prog="sge bench exploration")
    p.add_argument("--worlds", nargs="+", default=list(WORLDS))
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--budget", type=float, default=1800.0, help="sim seconds per run (Table III uses 1200)")
    p.add_argument("--tables", nargs="+", default=["I", "II", "III"])
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--profile", choices=["fast", "full"], default="fast", help="sensor profile (sge.mission.variants)")
    p.add_argument("--out", type=Path, default=Path("results/bench/exploration"))
    args = p.parse_args(argv)
    jobs = jobs_for(args.tables, args.worlds, args.seeds, args.budget, args.out, args.profile)
    print(f"{len(jobs)} missions on {args.jobs} process(es)")
    with mp.get_context("spawn").Pool(args.jobs) as pool:
        results = []
        for job, result in zip(jobs, pool.imap(_run, jobs), strict=True):
            result["budget_s"] = job["budget_s"]
            results.append(result)
            print(f"{result['world']:>13} {result['planner']:<22} seed {result['seed']}: "
                  f"{result['explored_volume']:8.0f} m³ {result['coverage']:5.1f} % {result['distance']:7.0f} m "
                  f"stuck {result['stuck_events']} {'complete' if result['complete'] else result['end_reason']}")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps(results, indent=2))
    command = "sge bench exploration " + " ".join(argv)
    markdown = tables_markdown(results, args.seeds, command.strip())
    (args.out / "tables.md").write_text(markdown)
    print(markdown)
    return 0
