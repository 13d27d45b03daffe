"""The relocation graph of traversed positions and the A* path along it (paper §III-B)."""

from __future__ import annotations

import networkx as nx
import numpy as np

from schemas import Header, RelocationGraph
from services.supervisor import checks


class TraversedGraph:
    """Node ``i`` is at ``positions[i]``; edges join nodes within ``connect_radius``, weighted by length."""

    def __init__(self, node_spacing: float, connect_radius: float):
        self.node_spacing = node_spacing
        self.connect_radius = connect_radius
        self.graph = nx.Graph()
        self.positions = np.zeros((0, 3))

    def update(self, robot: np.ndarray) -> bool:
        """Add a node where the robot is farther than ``node_spacing`` from every node; True if added."""
        distances = np.linalg.norm(self.positions - robot, axis=1)
        if len(distances) and distances.min() <= self.node_spacing:
            return False
        new = len(self.positions)
        self.graph.add_node(new)
        for other in np.flatnonzero(distances <= self.connect_radius).tolist():
            self.graph.add_edge(new, other, weight=float(distances[other]))
        self.positions = np.vstack([self.positions, robot[None, :]])
        return True

    def nearest(self, point: np.ndarray) -> int:
        return int(np.argmin(np.linalg.norm(self.positions - point, axis=1)))

    def heuristic(self, a: int, b: int) -> float:
        return float(np.linalg.norm(self.positions[a] - self.positions[b]))

    def astar(self, start: int, goal: int) -> list[int]:
        return nx.astar_path(self.graph, start, goal, heuristic=self.heuristic, weight="weight")

    def relocation_path(self, robot: np.ndarray, goal: np.ndarray) -> list[np.ndarray]:
        """Node positions to drive through before ``goal`` (v_s itself excluded, v_g included).

        Empty when the graph is empty, when v_s == v_g, or when the two are not connected.
        """
        if len(self.positions) == 0:
            return []
        v_s, v_g = self.nearest(robot), self.nearest(goal)
        if v_s == v_g:
            return []
        try:
            path = self.astar(v_s, v_g)
        except nx.NetworkXNoPath:
            return []
        return [self.positions[i].copy() for i in path[1:]]

    def drop_edge(self, a: np.ndarray, b: np.ndarray) -> bool:
        """Forget the edge between the nodes nearest ``a`` and ``b`` (a leg the nav stack could not drive:
        edges join nodes by distance alone, e.g. through a wall); True if there was one."""
        if len(self.positions) == 0:
            return False
        u, v = self.nearest(a), self.nearest(b)
        if not self.graph.has_edge(u, v):
            return False
        self.graph.remove_edge(u, v)
        return True

    def path_to_unlooked(self, robot: np.ndarray, looked: np.ndarray, spacing: float) -> list[np.ndarray]:
        """Node positions to the node nearest along the graph that is farther than ``spacing`` from every
        ``looked`` place (v_s excluded); empty when there is none."""
        if len(self.positions) == 0:
            return []
        far = np.ones(len(self.positions), bool)
        for place in looked:
            far &= np.linalg.norm(self.positions - place, axis=1) > spacing
        if not far.any():  # the usual case once idle near the end: no search (it runs on every message)
            return []
        lengths, paths = nx.single_source_dijkstra(self.graph, self.nearest(robot), weight="weight")
        reachable = [n for n in lengths if far[n]]
        if not reachable:
            return []
        target = min(reachable, key=lengths.__getitem__)
        return [self.positions[i].copy() for i in paths[target][1:]] or [self.positions[target].copy()]

    def message(self, now: float) -> RelocationGraph:
        edges = np.array(list(self.graph.edges()), dtype=np.int32).reshape(-1, 2)
        return RelocationGraph(header=Header(stamp=now), nodes=self.positions, edges=edges)

    def to_state(self) -> dict:
        return {
            "node_spacing": self.node_spacing,
            "connect_radius": self.connect_radius,
            "positions": self.positions.tolist(),
            "edges": [[a, b, w] for a, b, w in self.graph.edges(data="weight")],
        }

    @classmethod
    def from_state(cls, state: dict) -> TraversedGraph:
        graph = cls(checks.positive(state["node_spacing"]), checks.positive(state["connect_radius"]))
        graph.positions = checks.points(state["positions"])
        n = len(graph.positions)
        graph.graph.add_nodes_from(range(n))
        graph.graph.add_weighted_edges_from(
            [(checks.index(a, n), checks.index(b, n), checks.length(w)) for a, b, w in checks.items(state["edges"])]
        )
        return graph

    def __len__(self) -> int:
        return len(self.positions)
