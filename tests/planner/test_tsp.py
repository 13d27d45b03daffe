import numpy as np
import pytest

from services.planner.core import Planner, PlannerParams
from services.planner.tsp import SolverSettings, cheapest_insertion, route_cost, solve_path
from tests.planner.conftest import brute_force

FAST = SolverSettings(solution_limit=50)  # deterministic: a busy CPU cannot change the answer


def random_cost(rng, n: int, ending: str) -> np.ndarray:
    points = rng.uniform(0, 100, size=(n + 1, 2))
    cost = np.rint(np.linalg.norm(points[:, None] - points[None], axis=-1) * 10).astype(np.int64)
    if ending == "open":
        cost[:, 0] = 0
    elif ending == "home":
        home = rng.uniform(0, 100, size=2)
        cost[:, 0] = np.rint(np.linalg.norm(points - home, axis=1) * 10)
        cost[0, 0] = 0
    return cost


@pytest.mark.parametrize("ending", ["open", "home", "closed"])
@pytest.mark.parametrize("n", [4, 6, 8, 9])
def test_solver_matches_brute_force(rng, n, ending):
    for _ in range(3 if n < 9 else 1):
        cost = random_cost(rng, n, ending)
        route = solve_path(cost, FAST)
        assert sorted(route.order.tolist()) == list(range(1, n + 1))
        assert route.cost == route_cost(cost, route.order)
        assert route.cost == brute_force(cost)


@pytest.mark.parametrize("return_to", ["none", "origin", "mission_start"])
def test_planner_plan_is_optimal_in_metres(rng, return_to):
    """Open path from the robot (zero return), or with the return cost to a start position."""
    for n in (5, 7, 9):
        planner = Planner(PlannerParams(solution_limit=50, merge_radius=0, return_to=return_to))
        planner.set_robot(np.array([10.0, -5.0, 0.0]))  # becomes the mission start
        planner.set_robot(rng.uniform(-50, 50, size=3))
        points = rng.uniform(-50, 50, size=(n, 3))
        planner.add_waypoints(points, np.ones(n), stamp=1.0)
        plan = planner.solve()
        everything = np.vstack([planner.robot, points])
        metres = np.linalg.norm(everything[:, None] - everything[None], axis=-1)
        home = {"none": None, "origin": np.zeros(3), "mission_start": np.array([10.0, -5.0, 0.0])}[return_to]
        metres[:, 0] = 0.0 if home is None else np.linalg.norm(everything - home, axis=1)
        metres[0, 0] = 0.0
        assert sorted(plan.ids) == list(range(n))
        # the solver works in millimetres: at most half a millimetre of rounding per arc
        assert plan.cost == pytest.approx(brute_force(metres), abs=1e-3 * (n + 1))


def test_cheapest_insertion_and_warm_start_keep_a_permutation(rng):
    cost = random_cost(rng, 30, "open")
    order = rng.permutation(np.arange(1, 31))
    kept, new = [int(i) for i in order if i <= 25], [26, 27, 28, 29, 30]
    initial = cheapest_insertion(cost, kept, new)
    assert sorted(initial) == list(range(1, 31))
    assert [i for i in initial if i <= 25] == kept  # survivors keep their relative order
    route = solve_path(cost, FAST, initial)
    assert route.warm
    assert sorted(route.order.tolist()) == list(range(1, 31))
    assert route.cost <= route_cost(cost, initial)


def test_invalid_warm_start_is_refused(rng):
    with pytest.raises(ValueError):
        solve_path(random_cost(rng, 6, "open"), FAST, [1, 2, 3])


def test_solution_limit_is_deterministic(rng):
    cost = random_cost(rng, 40, "open")
    settings = SolverSettings(solution_limit=30)
    first, second = solve_path(cost, settings), solve_path(cost, settings)
    assert first.order.tolist() == second.order.tolist()
    assert first.cost == second.cost


def test_tiny_instances_need_no_search():
    assert solve_path(np.zeros((1, 1), dtype=int), FAST).order.tolist() == []
    cost = np.array([[0, 5, 1], [0, 0, 1], [0, 1, 0]])
    assert solve_path(cost, FAST).order.tolist() == [2, 1]


def test_a_starved_budget_still_returns_a_valid_route(rng):
    cost = random_cost(rng, 150, "open")
    initial = list(rng.permutation(np.arange(1, 151)))
    for start in (None, initial):
        route = solve_path(cost, SolverSettings(time_limit_ms=0.01), start)
        assert sorted(route.order.tolist()) == list(range(1, 151))
        assert route.cost == route_cost(cost, route.order)


def test_receding_horizon_keeps_a_valid_warm_started_plan(rng):
    planner = Planner(PlannerParams(solution_limit=15, merge_radius=0, max_nodes=40))
    planner.set_robot(np.zeros(3))
    planner.add_waypoints(rng.uniform(-50, 50, (30, 3)), np.ones(30), stamp=0.0)
    assert not planner.solve().warm  # nothing to start from yet
    for step in range(15):
        gone = rng.choice(planner.order, size=int(rng.integers(1, 4)), replace=False)
        planner.set_robot(planner.goals.get(planner.order[0]).point)
        planner.remove(gone.tolist())
        planner.add_waypoints(rng.uniform(-50, 50, (3, 3)), np.ones(3), stamp=float(step + 1))
        plan = planner.solve()
        assert plan.warm
        assert sorted(plan.ids) == sorted(w.id for w in planner.goals.waypoints())
        assert len(set(plan.ids)) == len(plan.ids)


def test_shared_budget_keeps_the_cheaper_of_warm_and_fresh(rng):
    from services.planner.tsp import solve_receding

    cost = random_cost(rng, 25, "open")
    poor_start = list(range(1, 26))
    settings = SolverSettings(solution_limit=20, warm_share=0.5)
    route = solve_receding(cost, settings, poor_start)
    warm = solve_path(cost, settings.model_copy(update={"solution_limit": 10}), poor_start)
    cold = solve_path(cost, settings.model_copy(update={"solution_limit": 10}))
    assert route.cost == min(warm.cost, cold.cost)
    assert sorted(route.order.tolist()) == list(range(1, 26))
