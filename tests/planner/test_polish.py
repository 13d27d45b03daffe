import numpy as np
import pytest

from services.planner.polish import neighbour_lists, polish
from services.planner.tsp import SolverSettings, route_cost, solve_path
from tests.planner.conftest import brute_force
from tests.planner.test_tsp import random_cost


@pytest.mark.parametrize("ending", ["open", "home", "closed"])
def test_polish_never_worsens_and_keeps_a_permutation(rng, ending):
    for n in (4, 5, 12, 40, 100):
        cost = random_cost(rng, n, ending)
        for order in (rng.permutation(np.arange(1, n + 1)), solve_path(cost, SolverSettings(solution_limit=5)).order):
            polished = polish(cost, order, kicks=20)
            assert sorted(polished.tolist()) == list(range(1, n + 1))  # node 0 stays the fixed start
            assert route_cost(cost, polished) <= route_cost(cost, order)


def test_polish_prices_an_asymmetric_matrix_exactly(rng):
    cost = rng.integers(1, 1000, size=(30, 30))
    np.fill_diagonal(cost, 0)
    order = rng.permutation(np.arange(1, 30))
    polished = polish(cost, order, kicks=50)
    assert sorted(polished.tolist()) == list(range(1, 30))
    assert route_cost(cost, polished) < route_cost(cost, order)


def test_polish_is_deterministic_for_a_seed(rng):
    cost = random_cost(rng, 60, "open")
    order = rng.permutation(np.arange(1, 61))
    runs = [polish(cost, order, kicks=40, seed=3).tolist() for _ in range(2)]
    assert runs[0] == runs[1]
    settings = SolverSettings(solution_limit=10)
    assert solve_path(cost, settings).order.tolist() == solve_path(cost, settings).order.tolist()


def test_deadline_stops_the_kicks(rng):
    cost = random_cost(rng, 50, "open")
    calls = []
    polished = polish(cost, np.arange(1, 51), deadline=lambda: calls.append(1) or len(calls) > 3)
    assert len(calls) == 4 and sorted(polished.tolist()) == list(range(1, 51))


def test_neighbour_lists_skip_the_node_itself_and_the_start(rng):
    lists = neighbour_lists(random_cost(rng, 20, "closed"), 5)
    assert lists.shape == (21, 5)
    assert all(k not in row and 0 not in row for k, row in enumerate(lists))


@pytest.mark.parametrize("ending", ["open", "closed"])
def test_polish_reaches_the_optimum_at_least_as_often_on_9_nodes(rng, ending):
    unpolished, polished = SolverSettings(solution_limit=2, polish_share=0), SolverSettings(solution_limit=2)
    hits = {"before": 0, "after": 0}
    for _ in range(25):
        cost = random_cost(rng, 9, ending)
        best = brute_force(cost)
        hits["before"] += solve_path(cost, unpolished).cost == best
        hits["after"] += solve_path(cost, polished).cost == best
    assert hits["after"] >= hits["before"], hits
    assert hits["after"] >= 22, hits  # measured: 24-25 of 25 (before: fewer)
