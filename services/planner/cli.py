"""``sge tsp solve FILE.tsp``: solve a TSPLIB EUC_2D instance with the planner's solver core;
``sge tsp bench DIR``: every ``*.tsp`` in DIR against its optimum in ``DIR/optimal-lengths.txt``.

The route starts at the file's first node. ``--closed`` (the default) returns to it at full cost,
as TSPLIB optima are defined; ``--open`` ends anywhere (the planner's zero return cost). The last
line is stable for scripts: ``length=7542 time_ms=50.3 startup_ms=1100.0 nodes=52 closed=true``:
``time_ms`` is the solve alone, ``startup_ms`` what came before it in this process (compiling or loading
the compiled polish, as the planner service does once when it starts). ``bench`` prints one row per
instance and last ``mean_gap=0.36 worst_gap=1.70 instances=20`` (% above the optimum).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from services.planner import polish
from services.planner.tsp import FirstSolution, SolverSettings, solve_path
from services.planner.tsplib import TsplibError, read_instance, read_optima, tour_length


def _add_solver_options(command: argparse.ArgumentParser) -> None:
    shape = command.add_mutually_exclusive_group()
    shape.add_argument("--closed", dest="closed", action="store_true", default=True, help="return to the first node (default)")
    shape.add_argument("--open", dest="closed", action="store_false", help="open path from the first node, no return")
    command.add_argument("--time-limit-ms", type=float, default=50.0)
    command.add_argument("--solution-limit", type=int, help="deterministic budget instead of the time limit")
    command.add_argument("--first-solution", choices=FirstSolution.__args__, default=SolverSettings().first_solution)
    command.add_argument("--clock", choices=["wall", "cpu"], default="wall",
                         help="what the time limit counts: wall-clock time, or this thread's CPU time")


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="sge tsp", description="TSP tools on the planner's solver core")
    commands = parser.add_subparsers(dest="command", required=True)
    solve = commands.add_parser("solve", help="solve a TSPLIB EUC_2D file")
    solve.add_argument("file", type=Path)
    _add_solver_options(solve)
    solve.add_argument("--show-tour", action="store_true", help="print the tour (TSPLIB node numbers) first")
    bench = commands.add_parser("bench", help="solve every *.tsp in a folder, against DIR/optimal-lengths.txt")
    bench.add_argument("folder", type=Path)
    _add_solver_options(bench)
    return parser.parse_args(argv)


def solve_instance(path: Path, closed: bool, settings: SolverSettings) -> tuple[list[int], int, float]:
    """Tour as TSPLIB node numbers (from 1), its TSPLIB length and the solve time in ms."""
    distances = read_instance(path).distances()
    cost = distances.copy()
    if not closed:
        cost[:, 0] = 0  # ending anywhere costs nothing
    route = solve_path(cost, settings)
    tour = np.concatenate(([0], route.order))
    return (tour + 1).tolist(), tour_length(distances, tour, closed), route.solve_ms


def main(argv: list[str]) -> int:
    args = parse_args(argv)
    if args.time_limit_ms <= 0 or (args.solution_limit is not None and args.solution_limit < 1):
        print("sge tsp: --time-limit-ms and --solution-limit must be positive", file=sys.stderr)
        return 2
    settings = SolverSettings(
        time_limit_ms=args.time_limit_ms, solution_limit=args.solution_limit, first_solution=args.first_solution,
        budget_clock=args.clock,
    )
    started = time.perf_counter()
    polish.warm_up()
    startup_ms = (time.perf_counter() - started) * 1e3
    try:
        if args.command == "bench":
            return bench(args.folder, args.closed, settings)
        tour, length, ms = solve_instance(args.file, args.closed, settings)
    except (TsplibError, OSError) as e:
        print(f"sge tsp: {e}", file=sys.stderr)
        return 2
    if args.show_tour:
        print("tour=" + " ".join(map(str, tour)))
    print(f"length={length} time_ms={ms:.1f} startup_ms={startup_ms:.1f} nodes={len(tour)} closed={str(args.closed).lower()}")
    return 0


def bench(folder: Path, closed: bool, settings: SolverSettings) -> int:
    """One row per instance with an optimum, then the mean and worst gap (% above the optimum)."""
    optima = read_optima(folder / "optimal-lengths.txt")
    files = [path for path in sorted(folder.glob("*.tsp")) if path.stem in optima]
    if not files:
        print(f"sge tsp: no *.tsp in {folder} with an optimum in its optimal-lengths.txt", file=sys.stderr)
        return 2
    gaps = []
    for path in files:
        tour, length, ms = solve_instance(path, closed, settings)
        gaps.append(100.0 * (length - optima[path.stem]) / optima[path.stem])
        print(f"{path.stem:<12} nodes={len(tour):<4} optimum={optima[path.stem]:<8} length={length:<8} "
              f"gap={gaps[-1]:.2f}% time_ms={ms:.1f}")
    print(f"mean_gap={np.mean(gaps):.2f} worst_gap={max(gaps):.2f} instances={len(gaps)}")
    return 0
