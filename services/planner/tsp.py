"""Open TSP from a fixed start, solved with OR-Tools routing and Guided Local Search.

Node 0 is the start (the robot). ``cost[i, j]`` is the integer cost of going from i to j, and
``cost[j, 0]`` is the cost of *ending* at j: zero for an open path (the paper's default), the
distance to a home position for the return-cost variant, the distance back to node 0 for a closed
tour. The route is 0 -> order... -> 0, so one model covers all three.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from ortools.constraint_solver import pywrapcp, routing_enums_pb2
from pydantic import BaseModel, Field

from services.planner.polish import polish

FirstSolution = Literal[
    "PATH_CHEAPEST_ARC", "SAVINGS", "CHRISTOFIDES", "LOCAL_CHEAPEST_INSERTION",
    "GLOBAL_CHEAPEST_ARC", "PARALLEL_CHEAPEST_INSERTION", "AUTOMATIC",
]
Metaheuristic = Literal["GUIDED_LOCAL_SEARCH", "GREEDY_DESCENT", "SIMULATED_ANNEALING", "TABU_SEARCH"]

# Operators that only matter for several vehicles, pickups/deliveries or optional visits: with one
# vehicle visiting every node they find nothing and cost search time.
_MULTI_ROUTE_OPERATORS = (
    "use_relocate_pair", "use_light_relocate_pair", "use_exchange_pair", "use_cross",
    "use_relocate_subtrip", "use_exchange_subtrip", "use_make_active", "use_make_inactive",
    "use_make_chain_inactive", "use_swap_active", "use_swap_active_chain", "use_shortest_path_swap_active",
    "use_relocate_path_global_cheapest_insertion_insert_unperformed",
    "use_global_cheapest_insertion_visit_types_lns", "use_local_cheapest_insertion_visit_types_lns",
)
_BOOL_TRUE, _BOOL_FALSE = 3, 2  # operations_research.OptionalBoolean
_READ_OUT_MS = 2.0  # kept from the search budget for reading the route back
_POLISH_STOP_MS = 2.5  # the polish stops this early: one kick may still be running at the deadline


class SolverSettings(BaseModel):
    """How one solve is run. ``time_limit_ms`` covers the whole solve (model build + search)."""

    time_limit_ms: float = Field(50.0, gt=0)  # wall-clock budget per solve (ms)
    # Deterministic budget: when set, the search stops after this many solutions and no wall-clock
    # limit decides the result (same input -> same route), e.g. for runs on the in-memory bus.
    solution_limit: int | None = Field(None, ge=1)
    # "wall": the time limit is wall-clock time (real time on the robot). "cpu": it is this thread's
    # CPU time, as if the solver had a core to itself (benchmarks on a shared machine); checked by
    # a search callback (which itself costs search time), with a wall-clock cap of 20 x the limit.
    budget_clock: Literal["wall", "cpu"] = "wall"
    first_solution: FirstSolution = "CHRISTOFIDES"  # the best cold start measured (bench/planner.py)
    metaheuristic: Metaheuristic = "GUIDED_LOCAL_SEARCH"
    gls_lambda: float = Field(0.1, gt=0)  # guided_local_search_lambda_coefficient
    use_full_propagation: bool = False
    lin_kernighan: bool = True  # OR-Tools' Lin-Kernighan operator (costly per move)
    trim_operators: bool = True  # switch off the multi-vehicle operators listed above
    # With a warm start: the share of the budget for the search from the previous order; the rest
    # goes to a cold solve and the cheaper route wins. A warm-started GLS can stay in the basin of
    # an order that the changes made poor; a fresh start gets it out. Which share is best depends
    # on the time limit (the longer it is, the more often the cold solve wins): see bench/planner.py.
    warm_share: float = Field(1.0, gt=0, le=1)
    # The compiled polish (polish.py) on the search's result: this share of the time limit is kept
    # from the search for it (0: no polish); in solution_limit mode it runs polish_kicks kicks instead.
    polish_share: float = Field(0.6, ge=0, lt=1)
    polish_kicks: int = Field(60, ge=0)
    polish_neighbours: int = Field(12, ge=1)
    polish_seed: int = 0


@dataclass(frozen=True)
class Route:
    order: np.ndarray  # node indices 1..n in visiting order
    cost: int  # integer cost including the final arc back to node 0
    solve_ms: float  # wall clock, what the time limit bounds
    warm: bool  # the search started from the given order
    cpu_ms: float = 0.0  # this thread's CPU time over the solve (below solve_ms when the CPU is shared)
    fallback: bool = False  # no search result in time: the warm start (or cheapest insertion) as it was


def route_cost(cost: np.ndarray, order) -> int:
    path = np.concatenate(([0], np.asarray(order, dtype=np.int64), [0]))
    return int(cost[path[:-1], path[1:]].sum())


def cheapest_insertion(cost: np.ndarray, order, new_nodes) -> list[int]:
    """Insert each new node where it lengthens the route 0 -> order -> 0 least (warm-start repair)."""
    route = list(order)
    for node in new_nodes:
        path = np.array([0, *route, 0], dtype=np.int64)
        a, b = path[:-1], path[1:]
        delta = cost[a, node] + cost[node, b] - cost[a, b]
        route.insert(int(np.argmin(delta)), int(node))
    return route


def search_parameters(settings: SolverSettings, budget_ms: float):
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = getattr(routing_enums_pb2.FirstSolutionStrategy, settings.first_solution)
    params.local_search_metaheuristic = getattr(
        routing_enums_pb2.LocalSearchMetaheuristic, settings.metaheuristic
    )
    params.guided_local_search_lambda_coefficient = settings.gls_lambda
    params.use_full_propagation = settings.use_full_propagation
    operators = params.local_search_operators
    operators.use_lin_kernighan = _BOOL_TRUE if settings.lin_kernighan else _BOOL_FALSE
    if settings.trim_operators:
        for name in _MULTI_ROUTE_OPERATORS:
            setattr(operators, name, _BOOL_FALSE)
    if settings.solution_limit is not None:
        params.solution_limit = settings.solution_limit
    else:
        params.time_limit.FromMilliseconds(max(1, int(budget_ms)))
    return params


def _trivial(cost: np.ndarray) -> list[int] | None:
    """Exact answer without a search for up to 3 nodes (every permutation is tried)."""
    n = len(cost) - 1
    if n > 3:
        return None
    if n <= 1:
        return list(range(1, n + 1))
    from itertools import permutations

    return list(min(permutations(range(1, n + 1)), key=lambda o: (route_cost(cost, o), o)))


def solve_path(cost: np.ndarray, settings: SolverSettings, initial=None) -> Route:
    """Best route 0 -> all nodes -> 0 found within the budget; ``initial`` (a permutation of 1..n) warm-starts it."""
    start, cpu_start = time.perf_counter(), time.thread_time()
    cost = np.asarray(cost, dtype=np.int64)
    n = len(cost) - 1
    if initial is not None and sorted(initial) != list(range(1, n + 1)):
        raise ValueError(f"initial order is not a permutation of 1..{n}")
    trivial = _trivial(cost)
    if trivial is not None:
        return Route(np.array(trivial, dtype=np.int64), route_cost(cost, trivial), _ms(start), False, _cpu_ms(cpu_start))

    manager = pywrapcp.RoutingIndexManager(n + 1, 1, 0)
    routing = pywrapcp.RoutingModel(manager)
    routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitMatrix(cost.tolist()))
    params = search_parameters(settings, settings.time_limit_ms)
    routing.CloseModelWithParameters(params)
    search_ms = settings.time_limit_ms * (1 - settings.polish_share) - _READ_OUT_MS
    if settings.solution_limit is None and settings.budget_clock == "wall":  # what is left once built
        params.time_limit.FromMilliseconds(max(1, int(search_ms - _ms(start))))
    elif settings.solution_limit is None:
        params.time_limit.FromMilliseconds(int(20 * settings.time_limit_ms))
        routing.AddSearchMonitor(routing.solver().CustomLimit(_cpu_limit(cpu_start, search_ms)))

    assignment, warm = None, False
    if initial is not None:
        start_from = routing.ReadAssignmentFromRoutes([[manager.NodeToIndex(int(i)) for i in initial]], True)
        if start_from is not None:
            assignment, warm = routing.SolveFromAssignmentWithParameters(start_from, params), True
    if assignment is None:
        assignment, warm = routing.SolveWithParameters(params), False
    if assignment is None:  # out of time before a first solution (a starved CPU): keep a valid route
        order = np.array(initial if initial is not None else cheapest_insertion(cost, [], range(1, n + 1)))
        return Route(order, route_cost(cost, order), _ms(start), False, _cpu_ms(cpu_start), fallback=True)
    order = _polished(cost, _read_order(routing, manager, assignment), settings, start, cpu_start)
    return Route(order, route_cost(cost, order), _ms(start), warm, _cpu_ms(cpu_start))


def _polished(cost: np.ndarray, order: np.ndarray, settings: SolverSettings, start: float, cpu_start: float) -> np.ndarray:
    """The search's route after the polish, which runs until the solve's whole time limit is used."""
    if settings.polish_share == 0:
        return order
    if settings.solution_limit is not None:
        return polish(cost, order, settings.polish_neighbours, kicks=settings.polish_kicks, seed=settings.polish_seed)
    clock, begun = (time.perf_counter, start) if settings.budget_clock == "wall" else (time.thread_time, cpu_start)
    end = begun + (settings.time_limit_ms - _POLISH_STOP_MS) / 1e3
    if clock() >= end:  # the search ran over: no time left
        return order
    return polish(cost, order, settings.polish_neighbours, deadline=lambda: clock() >= end, seed=settings.polish_seed)


def solve_receding(cost: np.ndarray, settings: SolverSettings, initial=None) -> Route:
    """One re-solve of the receding horizon: warm start and fresh start share the budget (``warm_share``)."""
    if initial is None or settings.warm_share >= 1:
        return solve_path(cost, settings, initial)
    warm = solve_path(cost, _share(settings, settings.warm_share), initial)
    cold = solve_path(cost, _share(settings, 1 - settings.warm_share))
    best = warm if warm.cost <= cold.cost else cold
    return replace(best, solve_ms=warm.solve_ms + cold.solve_ms, cpu_ms=warm.cpu_ms + cold.cpu_ms)


def _share(settings: SolverSettings, share: float) -> SolverSettings:
    if settings.solution_limit is not None:
        return settings.model_copy(update={"solution_limit": max(1, round(settings.solution_limit * share))})
    return settings.model_copy(update={"time_limit_ms": settings.time_limit_ms * share})


def _read_order(routing, manager, assignment) -> np.ndarray:
    order, index = [], routing.Start(0)
    index = assignment.Value(routing.NextVar(index))
    while not routing.IsEnd(index):
        order.append(manager.IndexToNode(index))
        index = assignment.Value(routing.NextVar(index))
    return np.array(order, dtype=np.int64)


def _ms(start: float) -> float:
    return (time.perf_counter() - start) * 1e3


def _cpu_ms(start: float) -> float:
    return (time.thread_time() - start) * 1e3


def _cpu_limit(start: float, limit_ms: float):
    deadline = start + limit_ms / 1e3
    return lambda: time.thread_time() > deadline
