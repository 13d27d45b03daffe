import json

import networkx as nx
import numpy as np
import pytest

from services.supervisor.config import SupervisorConfig
from services.supervisor.core import Supervisor
from services.supervisor.explored import ExploredRegion
from services.supervisor.policy import TRANSITIONS, Action, Event, State
from services.supervisor.relocation import TraversedGraph
from services.supervisor.taboo import TabooStore, taboo_duration


@pytest.mark.parametrize(
    ("t_planned", "t_remaining", "c", "expected"),
    [(20.0, 5.0, 1.0, 225.0), (20.0, 5.0, 0.5, 112.5), (10.0, 14.0, 2.0, 32.0), (10.0, 10.0, 1.0, 30.0)],
)
def test_taboo_duration_formula_with_its_floor(t_planned, t_remaining, c, expected):
    assert taboo_duration(t_planned, t_remaining, c, minimum=30.0) == pytest.approx(expected)


def test_taboo_duration_cap():
    assert taboo_duration(100.0, 0.0, 1.0, minimum=30.0, maximum=600.0) == 600.0


def test_taboo_cube_expires_in_message_time():
    store = TabooStore()
    entry = store.add(np.array([1.0, 2.0, 0.0]), half_size=2.0, now=100.0, duration=40.0)
    assert entry.half_size == pytest.approx(2.0)
    assert entry.expires == 140.0
    assert not store.prune(139.9) and len(store) == 1
    assert store.prune(140.0) and len(store) == 0
    msg = store.message(140.0)
    assert msg.centres.shape == (0, 3) and msg.expires.shape == (0,)


def test_taboo_state_keeps_lifted_places_and_reads_the_older_list_of_entries():
    store = TabooStore()
    store.add(np.array([1.0, 2.0, 0.0]), half_size=1.0, now=0.0, duration=100.0)
    assert store.lift() == 1 and len(store) == 0
    again = store.add(np.array([1.5, 2.0, 0.0]), half_size=1.0, now=5.0, duration=100.0)
    assert again.retried and not store.liftable() and store.lift() == 0 and len(store) == 1
    restored = TabooStore.from_state(json.loads(json.dumps(store.to_state())))
    assert restored.entries == store.entries and restored.lifted == [(1.0, 2.0, 0.0)]
    older = TabooStore.from_state([{"centre": [0, 0, 0], "half_size": 2.0, "created": 1.0, "expires": 31.0}])
    assert len(older) == 1 and older.liftable() and older.lifted == []


def random_graph(seed: int) -> TraversedGraph:
    rng = np.random.default_rng(seed)
    graph = TraversedGraph(node_spacing=2.0, connect_radius=4.0)
    position = np.zeros(3)
    for _ in range(400):  # a random walk that keeps turning, so the graph has loops and shortcuts
        position = position + np.append(rng.normal(0.0, 1.5, 2), 0.0)
        graph.update(position)
    return graph


@pytest.mark.parametrize("seed", range(6))
def test_astar_matches_networkx_shortest_paths(seed):
    graph = random_graph(seed)
    rng = np.random.default_rng(100 + seed)
    component = max(nx.connected_components(graph.graph), key=len)
    nodes = sorted(component)
    assert len(nodes) > 20
    for _ in range(15):
        a, b = (int(v) for v in rng.choice(nodes, 2, replace=False))
        path = graph.astar(a, b)
        assert path[0] == a and path[-1] == b
        length = sum(graph.graph[u][v]["weight"] for u, v in zip(path, path[1:], strict=False))
        assert length == pytest.approx(nx.shortest_path_length(graph.graph, a, b, weight="weight"))


def test_graph_nodes_are_spaced_and_edges_are_euclidean():
    graph = TraversedGraph(node_spacing=2.0, connect_radius=3.5)
    for x in np.arange(0.0, 10.01, 0.5):
        graph.update(np.array([x, 0.0, 0.0]))
    xs = graph.positions[:, 0]
    assert np.all(np.diff(xs) > 2.0) and np.all(np.diff(xs) <= 2.5 + 1e-9)
    for u, v, w in graph.graph.edges(data="weight"):
        assert w == pytest.approx(np.linalg.norm(graph.positions[u] - graph.positions[v]))
        assert w <= 3.5
    assert nx.is_connected(graph.graph)


def test_relocation_path_excludes_start_and_is_empty_when_start_is_goal_node():
    graph = TraversedGraph(node_spacing=2.0, connect_radius=3.5)
    for x in np.arange(0.0, 30.01, 0.5):
        graph.update(np.array([x, 0.0, 0.0]))
    path = graph.relocation_path(np.array([30.0, 0.0, 0.0]), np.array([-3.0, 1.0, 0.0]))
    assert path[-1].tolist() == graph.positions[0].tolist()
    assert len(path) == len(graph) - 1
    assert graph.relocation_path(np.array([0.2, 0.0, 0.0]), np.array([-25.0, 0.0, 0.0])) == []


def test_relocation_path_is_empty_between_disconnected_parts():
    graph = TraversedGraph(node_spacing=2.0, connect_radius=3.5)
    for x in (0.0, 2.5, 50.0, 52.5):
        graph.update(np.array([x, 0.0, 0.0]))
    assert graph.relocation_path(np.array([0.0, 0.0, 0.0]), np.array([52.5, 0.0, 0.0])) == []


def test_explored_region_marks_voxels_near_the_robot_only():
    region = ExploredRegion(voxel_size=1.0, radius=3.0)
    points = np.array([[0.5, 0.5, 0.0], [2.5, 0.2, -0.1], [3.5, 0.0, 0.0], [np.nan, 0.0, 0.0], [0.6, 0.4, 0.1]])
    fresh = region.add_scan(points, np.zeros(3))
    assert sorted(map(tuple, fresh.tolist())) == [(0, 0, 0), (2, 0, -1)]
    assert region.add_scan(points, np.zeros(3)).shape == (0, 3)
    assert len(region) == 2


def test_policy_table_uses_every_state_event_and_action_and_the_core_runs_each_action():
    assert {s for s, _ in TRANSITIONS} | {t for t, _ in TRANSITIONS.values()} == set(State)
    assert {e for _, e in TRANSITIONS} == set(Event)
    assert {a for _, a in TRANSITIONS.values()} == set(Action)
    actions = Supervisor(SupervisorConfig()).actions
    assert set(actions) == set(Action) and all(callable(run) for run in actions.values())
    assert all(s is not State.STARTING for s, _ in TRANSITIONS.values())  # no way back to "not started"


def _wall(x0, x1, y, step=0.1):
    """Returns of a 2.5 m wall along x at y (1 m above the robot's position is in the obstacle band)."""
    x = np.arange(x0, x1, step)
    return np.stack([x, np.full_like(x, y), np.full_like(x, 1.0)], axis=1)


def test_explored_region_reaches_farther_over_open_ground_but_not_through_a_doorway():
    ground = np.array([[5.0, 0.0, 0.0], [0.0, 5.0, 0.0], [-5.5, 0.0, 0.0], [7.0, 0.0, 0.0]])
    region = ExploredRegion(voxel_size=1.0, radius=3.0, open_radius=6.0, strip_width=1.5)
    fresh = {tuple(v) for v in region.add_scan(ground, np.zeros(3)).tolist()}
    assert fresh == {(5, 0, 0), (0, 5, 0), (-6, 0, 0)}  # open all round: 6 m, not the point 7 m off

    # a corridor wall at y = 1.5 with a 1 m doorway at x in [-0.5, 0.5]; the room's floor beyond it
    corridor = np.vstack([_wall(-8, -0.5, 1.5), _wall(0.5, 8, 1.5), _wall(-8, 8, -1.5)])
    room = np.array([[0.0, 4.0, 0.0], [0.0, 5.5, 0.0]])
    along = np.array([[5.0, 0.0, 0.0]])  # down the corridor, 3 m wide: a 1.5 m strip runs free
    region = ExploredRegion(voxel_size=1.0, radius=3.0, open_radius=6.0, strip_width=1.5)
    fresh = {tuple(v) for v in region.add_scan(np.vstack([corridor, room, along]), np.zeros(3)).tolist()}
    assert (5, 0, 0) in fresh
    assert not fresh & {(0, 4, 0), (0, 5, 0)}  # the room stays unexplored: its goals are still drawn

    off = ExploredRegion(voxel_size=1.0, radius=3.0)  # no open radius: the near radius alone, as before
    assert {tuple(v) for v in off.add_scan(ground, np.zeros(3)).tolist()} == set()
