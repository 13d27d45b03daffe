"""A forest: gently rolling grass (about 150 x 150 m) crossed by a connected network of winding
hiking trails (class trail, 1.5-2.5 m wide), with trees, rocks and patches of undergrowth and bushes.

The ground is one Delaunay triangulation whose vertices follow the trail edges, so trail labels
have clean borders without a fine grid everywhere.
"""

from __future__ import annotations

import networkx as nx
import numpy as np
from scipy.spatial import Delaunay, cKDTree

from schemas.classes import CLASS_ID
from sim_bridge.world import World
from sim_bridge.worlds.builder import MeshBuilder


def make_forest_trail(
    seed: int = 0,
    size: float = 150.0,
    trees: int = 160,
    rocks: int = 40,
    patches: int = 22,
    hills: float = 1.5,
) -> World:
    rng = np.random.default_rng(seed)
    half = size / 2
    height = _terrain(rng, hills)
    trails = _trail_network(rng, half)
    centre = np.concatenate([t[0] for t in trails])
    half_width = np.concatenate([np.full(len(t[0]), t[1] / 2) for t in trails])
    tree_index = cKDTree(centre)

    def trail_clearance(points):
        dist, idx = tree_index.query(points)
        return dist - half_width[idx]

    builder = MeshBuilder()
    patch_centres = rng.uniform(-half + 8, half - 8, size=(patches, 2))
    patch_radii = rng.uniform(4.0, 9.0, size=patches)
    patch_lobes = rng.uniform(0, 2 * np.pi, size=(patches, 2))
    in_patch = _patch_test(patch_centres, 0.8 * patch_radii, patch_lobes)
    _add_ground(builder, half, trails, trail_clearance, height, in_patch)
    occupied: list[tuple[float, float, float]] = []
    _scatter(builder, rng, trees, half, trail_clearance, height, occupied, 1.5, "tree")
    _scatter(builder, rng, rocks, half, trail_clearance, height, occupied, 0.8, "rock")
    for (cx, cy), radius in zip(patch_centres, patch_radii, strict=True):
        bushes = rng.uniform(-radius, radius, size=(int(rng.integers(5, 14)), 2)) + (cx, cy)
        _scatter(
            builder, rng, len(bushes), half, trail_clearance, height, occupied, 0.8, "bush", candidates=bushes
        )
    start = int(np.argmin(np.linalg.norm(centre, axis=1)))
    step = centre[min(start + 1, len(centre) - 1)] - centre[max(start - 1, 0)]
    meta = {
        "classes": ["grass", "trail", "vegetation", "tree_trunk", "rock"],
        "region": [-half + 1, -half + 1, half - 1, half - 1],
        "trails": [{"points": t[0].round(2).tolist(), "width": float(t[1])} for t in trails],
    }
    spawn = (float(centre[start, 0]), float(centre[start, 1]), float(np.arctan2(step[1], step[0])))
    return builder.build("forest_trail", spawn, seed, meta)


def _terrain(rng: np.random.Generator, amplitude: float):
    """A few long sine waves (40-90 m): slopes stay under about 10 degrees."""
    waves = []
    for _ in range(4):
        direction = rng.uniform(0, 2 * np.pi)
        k = 2 * np.pi / rng.uniform(40, 90)
        waves.append((k * np.cos(direction), k * np.sin(direction), rng.uniform(0, 2 * np.pi)))

    def z(x, y):
        return amplitude / 2 * sum(np.sin(kx * x + ky * y + p) for kx, ky, p in waves)

    return z


def _trail_network(rng: np.random.Generator, half: float) -> list[tuple[np.ndarray, float]]:
    """Junctions joined by a spanning tree plus two loops; each edge a winding 0.5 m polyline."""
    nodes: list[np.ndarray] = []
    while len(nodes) < 9:
        p = rng.uniform(-half + 15, half - 15, 2)
        if all(np.linalg.norm(p - q) > 28 for q in nodes):
            nodes.append(p)
    for _ in range(3):  # trailheads on the border
        side, t = int(rng.integers(4)), rng.uniform(-half + 20, half - 20)
        nodes.append(np.array([[t, -half], [t, half], [-half, t], [half, t]][side], float))
    graph = nx.Graph()
    for i in range(len(nodes)):
        for j in range(i + 1, len(nodes)):
            graph.add_edge(i, j, weight=float(np.linalg.norm(nodes[i] - nodes[j])))
    tree = nx.minimum_spanning_tree(graph)
    extra = sorted(
        (d["weight"], a, b)
        for a, b, d in graph.edges(data=True)
        if not tree.has_edge(a, b) and a < 9 and b < 9
    )
    edges = list(tree.edges()) + [(a, b) for _, a, b in extra[:2]]
    return [(_winding(rng, nodes[a], nodes[b], half), float(rng.uniform(1.5, 2.5))) for a, b in edges]


def _winding(rng: np.random.Generator, a: np.ndarray, b: np.ndarray, half: float) -> np.ndarray:
    length = float(np.linalg.norm(b - a))
    t = np.linspace(0, 1, max(2, int(length / 0.5)))
    normal = np.array([a[1] - b[1], b[0] - a[0]]) / length
    sway = sum(rng.uniform(-1, 1) * np.sin(k * np.pi * t) / k for k in (1, 2, 3))
    points = a + np.outer(t, b - a) + np.outer(min(10.0, 0.15 * length) * sway, normal)
    return np.clip(points, -half, half)


def _patch_test(centres: np.ndarray, radii: np.ndarray, lobes: np.ndarray):
    """Undergrowth patches: discs with a wavy border, r(θ) = R (1 + 0.2 sin 3θ + 0.15 sin 5θ)."""

    def boundary(k: int, theta: np.ndarray) -> np.ndarray:
        return radii[k] * (1 + 0.2 * np.sin(3 * theta + lobes[k, 0]) + 0.15 * np.sin(5 * theta + lobes[k, 1]))

    def inside(points: np.ndarray) -> np.ndarray:
        hit = np.zeros(len(points), bool)
        for k, c in enumerate(centres):
            d = points - c
            hit |= np.hypot(d[:, 0], d[:, 1]) < boundary(k, np.arctan2(d[:, 1], d[:, 0]))
        return hit

    def rims() -> np.ndarray:
        rings = []
        for k, c in enumerate(centres):
            theta = np.linspace(0, 2 * np.pi, int(2 * np.pi * radii[k] / 1.2), endpoint=False)
            for scale in (0.97, 1.03):  # vertices just inside and outside the border
                r = boundary(k, theta) * scale
                rings.append(c + np.column_stack([r * np.cos(theta), r * np.sin(theta)]))
        return np.concatenate(rings)

    inside.rims = rims
    return inside


def _add_ground(builder, half, trails, trail_clearance, height, in_patch) -> None:
    grid = np.arange(-half, half + 1e-9, 2.5)
    gx, gy = np.meshgrid(grid, grid, indexing="ij")
    base = np.column_stack([gx.ravel(), gy.ravel()])
    on_edge = (np.abs(base) >= half - 1e-9).any(axis=1)
    base = base[on_edge | (trail_clearance(base) > 0.7)]
    rims = []
    for points, width in trails:
        pts = points[::2] if len(points) > 4 else points  # a short edge (a trailhead by a junction) keeps all
        tangent = np.gradient(pts, axis=0)
        normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) / np.maximum(
            np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9
        )
        rims += [pts, pts + normal * width / 2, pts - normal * width / 2]
    rim = np.concatenate(rims + [in_patch.rims()])
    rim = rim[(np.abs(rim) < half - 0.3).all(axis=1)]
    xy = np.unique(np.round(np.concatenate([base, rim]), 3), axis=0)
    triangles = Delaunay(xy).simplices
    centroid = xy[triangles].mean(axis=1)
    labels = np.full(len(triangles), CLASS_ID["grass"], np.uint8)
    labels[in_patch(centroid)] = CLASS_ID["vegetation"]
    labels[trail_clearance(centroid) < 0] = CLASS_ID["trail"]
    a, b, c = (xy[triangles[:, k]] for k in range(3))
    ccw = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]) > 0
    triangles[~ccw] = triangles[~ccw][:, ::-1]
    builder.add(np.column_stack([xy, height(xy[:, 0], xy[:, 1])]), triangles, labels)


FOOTPRINT = {"tree": 0.4, "rock": 1.3, "bush": 1.0}  # m, radius kept free around each object


def _scatter(builder, rng, count, half, trail_clearance, height, occupied, margin, kind, candidates=None):
    """Place up to ``count`` objects clear of the trails (by ``margin``) and of each other, at
    random spots or at the given candidate spots."""
    spots = candidates if candidates is not None else rng.uniform(-half + 2, half - 2, size=(count * 40, 2))
    placed = 0
    for x, y in spots:
        if placed >= count:
            break
        if _free(x, y, FOOTPRINT[kind], margin, half, trail_clearance, occupied):
            _place(builder, rng, kind, x, y, float(height(x, y)))
            occupied.append((x, y, FOOTPRINT[kind]))
            placed += 1


def _free(x, y, radius, margin, half, trail_clearance, occupied) -> bool:
    if abs(x) > half - 2 or abs(y) > half - 2 or trail_clearance(np.array([[x, y]]))[0] < margin + radius:
        return False
    if not occupied:
        return True
    others = np.asarray(occupied)
    return bool((np.hypot(others[:, 0] - x, others[:, 1] - y) >= radius + others[:, 2] + 0.8).all())


def _place(builder, rng, kind: str, x: float, y: float, z: float) -> None:
    if kind == "tree":
        builder.tree(x, y, z, rng, crown_base=float(rng.uniform(2.2, 3.5)), size=float(rng.uniform(1.0, 1.4)))
    elif kind == "rock":  # half buried, at least 0.3 m showing
        radii = (rng.uniform(0.5, 1.3), rng.uniform(0.5, 1.3), rng.uniform(0.4, 0.9))
        builder.blob((x, y, z), radii, "rock", rng, roughness=0.25)
    else:  # a low bush
        radii = (rng.uniform(0.6, 1.1), rng.uniform(0.6, 1.1), rng.uniform(0.4, 0.8))
        builder.blob((x, y, z + 0.1), radii, "vegetation", rng, roughness=0.3, subdivisions=0)
