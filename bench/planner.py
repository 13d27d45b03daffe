"""``sge bench planner``: receding-horizon TSP quality and solve time, and TSPLIB closed tours.

(a) 20/50/100 random waypoints; each step the robot drives to the head of the plan (visited), a
few more waypoints are removed (explored, failed) and as many new ones arrive, then the planner
re-solves. Ours = the planner (incremental matrix, warm start from the previous order, GLS at the
time limit); cold = the same GLS at the same limit without the warm start; reference = the better
of two long GLS runs (from our route, and cold). Gaps are against the best of all of them.
(b) TSPLIB instances, closed tour: our solver settings against OR-Tools' defaults (cold GLS,
PATH_CHEAPEST_ARC, every operator) at the same time limit, against the known optimum.

``--clock cpu`` (default) counts the limits in this thread's CPU time, i.e. as if the solver had
a core to itself; on a shared machine a wall-clock limit would measure the neighbours' load.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from services.planner.core import Planner, PlannerParams
from services.planner.tsp import SolverSettings, solve_path
from services.planner.tsplib import read_instance, read_optima, tour_length

TSPLIB = Path(__file__).resolve().parents[1] / "tests" / "data" / "tsplib"
BASELINE = SolverSettings(first_solution="PATH_CHEAPEST_ARC", trim_operators=False)  # OR-Tools defaults + GLS


def parse_args(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge bench planner", description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[20, 50, 100])
    p.add_argument("--steps", type=int, default=50)
    p.add_argument("--time-limit-ms", type=float, default=50.0)
    p.add_argument("--reference-ms", type=float, default=1000.0,
                   help="the reference per step: the better of two GLS runs this long, from our route and cold")
    p.add_argument("--clock", choices=["cpu", "wall"], default="cpu",
                   help="what the time limits count: this thread's CPU time (a core of its own, the default) or wall time")
    p.add_argument("--repeats", type=int, default=5, help="TSPLIB solves per instance and solver")
    p.add_argument("--instances", nargs="+", default=["eil51", "berlin52", "kroA100"])
    p.add_argument("--set", dest="overrides", nargs="*", default=[], metavar="KEY=VALUE",
                   help="planner parameters for ours, e.g. first_solution=SAVINGS gls_lambda=0.2")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("results/bench/planner.json"))
    return p.parse_args(argv)


def our_params(args: argparse.Namespace, **fixed) -> PlannerParams:
    values = dict(item.split("=", 1) for item in args.overrides)
    return PlannerParams.model_validate({**values, "time_limit_ms": args.time_limit_ms, "budget_clock": args.clock, **fixed})


def receding_horizon(size: int, args: argparse.Namespace, extra: dict[str, PlannerParams] | None = None) -> dict:
    """The same sequence of goal-list changes is fed to ours (which drives the robot) and to ``extra``
    planner variants; each warm-starts from its own previous order."""
    rng = np.random.default_rng(args.seed + size)
    side = 15.0 * np.sqrt(size)  # keeps the waypoint density alike across sizes

    def sample(k: int) -> np.ndarray:
        return np.column_stack([rng.uniform(-side / 2, side / 2, (k, 2)), rng.uniform(0, 2, k)])

    params = our_params(args, merge_radius=0, max_nodes=size)
    variants = {"ours": params} | {k: v.model_copy(update={"merge_radius": 0, "max_nodes": size})
                                   for k, v in (extra or {}).items()}
    planners = {name: Planner(p) for name, p in variants.items()}
    first = sample(size)
    for planner in planners.values():
        planner.set_robot(np.zeros(3))
        planner.add_waypoints(first, np.ones(size), stamp=0.0)
        planner.solve()
    driver = planners["ours"]
    reference_settings = params.model_copy(update={"time_limit_ms": args.reference_ms})
    rows = []
    for step in range(args.steps):
        head = driver.order[0]
        robot = driver.goals.get(head).point  # the robot reached the head of the plan
        others = sorted(driver.order[1:])
        gone = [head, *rng.choice(others, size=int(rng.integers(0, 4)), replace=False).tolist()]
        new = sample(len(gone))
        routes = {}  # each planner's GoalRoute
        for name, planner in planners.items():
            planner.set_robot(robot)
            planner.remove(gone)
            planner.add_waypoints(new, np.ones(len(new)), stamp=float(step + 1))
            routes[name] = planner.solve()

        waypoints = driver.goals.waypoints()
        _, cost = driver.cost_matrix(waypoints)
        node_of = {w.id: k + 1 for k, w in enumerate(waypoints)}
        costs = {name: int(np.rint(route.cost * params.cost_scale)) for name, route in routes.items()}
        cold = solve_path(cost, params)
        best_start = min(costs, key=costs.get)
        reference = min(solve_path(cost, reference_settings, [node_of[i] for i in routes[best_start].ids]),
                        solve_path(cost, reference_settings), key=lambda solved: solved.cost)
        best = min(*costs.values(), cold.cost, reference.cost)
        row = {"step": step, "nodes": len(waypoints), "warm": routes["ours"].warm, "best_m": best / params.cost_scale,
               "cold_gap": 100 * (cold.cost / best - 1), "cold_ms": cold.solve_ms,
               "reference_gap": 100 * (reference.cost / best - 1)}
        for name, route in routes.items():
            row |= {f"{name}_gap": 100 * (costs[name] / best - 1), f"{name}_ms": route.solve_ms,
                    f"{name}_cpu_ms": route.cpu_ms}
        rows.append(row)
    return {"size": size, "steps": rows, **summarise(rows)}


def summarise(rows: list[dict]) -> dict:
    def col(name):
        return np.array([r[name] for r in rows])

    return {
        "ours_gap_mean": col("ours_gap").mean(), "ours_gap_p50": np.median(col("ours_gap")),
        "ours_gap_max": col("ours_gap").max(), "ours_gap_mean_after_10": col("ours_gap")[10:].mean(),
        "cold_gap_mean": col("cold_gap").mean(), "cold_gap_p50": np.median(col("cold_gap")),
        "reference_gap_mean": col("reference_gap").mean(),
        "ours_ms_p50": np.percentile(col("ours_ms"), 50), "ours_ms_p95": np.percentile(col("ours_ms"), 95),
        "cold_ms_p50": np.percentile(col("cold_ms"), 50), "cold_ms_p95": np.percentile(col("cold_ms"), 95),
        "warm_share": col("warm").mean(), "cpu_share": col("ours_cpu_ms").sum() / col("ours_ms").sum(),
    }


def tsplib_closed(name: str, optimum: int, args: argparse.Namespace) -> dict:
    distances = read_instance(TSPLIB / f"{name}.tsp").distances()
    ours_settings = our_params(args)
    baseline = BASELINE.model_copy(update={"time_limit_ms": args.time_limit_ms, "budget_clock": args.clock})
    result = {"instance": name, "nodes": len(distances), "optimum": optimum}
    for label, settings in (("ours", ours_settings), ("cold", baseline)):
        lengths, times, cpu = [], [], []
        for _ in range(args.repeats):
            route = solve_path(distances, settings)
            lengths.append(tour_length(distances, np.concatenate(([0], route.order))))
            times.append(route.solve_ms)
            cpu.append(route.cpu_ms)
        result[label] = {"lengths": lengths, "gap_mean": 100 * (np.mean(lengths) / optimum - 1),
                         "gap_best": 100 * (min(lengths) / optimum - 1),
                         "ms_p50": float(np.median(times)), "ms_max": float(max(times)),
                         "cpu_ms_p50": float(np.median(cpu))}
    return result


def print_tables(report: dict, console: Console) -> None:
    t = Table(title=f"(a) receding horizon, {report['steps']} steps, {report['time_limit_ms']:.0f} ms ({report['clock']} clock) "
                    f"per solve, % above the best known (reference: 2 x {report['reference_ms']:.0f} ms GLS)")
    for c in ("nodes", "ours mean", "ours p50", "ours mean 10+", "ours max", "cold mean", "cold p50", "ref mean",
              "ours ms p50/p95", "cold ms p50/p95", "cpu/wall"):
        t.add_column(c, justify="right")
    for r in report["receding_horizon"]:
        t.add_row(str(r["size"]), f"{r['ours_gap_mean']:.2f}%", f"{r['ours_gap_p50']:.2f}%",
                  f"{r['ours_gap_mean_after_10']:.2f}%", f"{r['ours_gap_max']:.2f}%",
                  f"{r['cold_gap_mean']:.2f}%", f"{r['cold_gap_p50']:.2f}%", f"{r['reference_gap_mean']:.2f}%",
                  f"{r['ours_ms_p50']:.1f}/{r['ours_ms_p95']:.1f}", f"{r['cold_ms_p50']:.1f}/{r['cold_ms_p95']:.1f}",
                  f"{100 * r['cpu_share']:.0f}%")
    console.print(t)
    t = Table(title=f"(b) TSPLIB closed tour, {report['time_limit_ms']:.0f} ms ({report['clock']} clock), "
                    f"{report['repeats']} runs, % above the optimum; cold = OR-Tools defaults + GLS")
    for c in ("instance", "optimum", "ours mean", "ours best", "ours ms p50/max (cpu)", "cold mean", "cold best",
              "cold ms p50/max (cpu)"):
        t.add_column(c, justify="right")
    for r in report["tsplib"]:
        o, c = r["ours"], r["cold"]
        t.add_row(r["instance"], str(r["optimum"]), f"{o['gap_mean']:.2f}%", f"{o['gap_best']:.2f}%",
                  f"{o['ms_p50']:.1f}/{o['ms_max']:.1f} ({o['cpu_ms_p50']:.1f})", f"{c['gap_mean']:.2f}%",
                  f"{c['gap_best']:.2f}%", f"{c['ms_p50']:.1f}/{c['ms_max']:.1f} ({c['cpu_ms_p50']:.1f})")
    console.print(t)


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    console = Console(width=170)
    started = time.perf_counter()
    optima = read_optima(TSPLIB / "optimal-lengths.txt")
    report = {
        "time_limit_ms": args.time_limit_ms, "clock": args.clock, "reference_ms": args.reference_ms, "steps": args.steps,
        "repeats": args.repeats, "params": our_params(args).model_dump(), "seed": args.seed,
        "machine": platform.platform(), "python": platform.python_version(),
        "receding_horizon": [], "tsplib": [],
    }
    for size in args.sizes:
        console.print(f"receding horizon: {size} waypoints ...")
        report["receding_horizon"].append(receding_horizon(size, args))
    for name in args.instances:
        report["tsplib"].append(tsplib_closed(name, optima[name], args))
    report["wall_s"] = time.perf_counter() - started
    print_tables(report, console)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(report, indent=1, default=float))
    console.print(f"wrote {args.out} ({report['wall_s']:.0f} s)")
    return 0
