"""The plain reference of eq. (1) and (2): the correctness oracle for services/sampler.

Written independently of the service's code: roles are read from the config by class name, distances
come from Dijkstra on the 8-connected pixel grid (scipy), and U is the formula as printed, term by
term in float64. The grid's edge weights are the steps of the config's ``distance_metric`` (STEPS:
OpenCV's 3x3 L2 chamfer, 0.955 along rows and columns and 1.3693 diagonally, or 1 and sqrt(2)), so
both compute the same metric: the shortest 8-connected path with those step costs. The service sums
the steps in fixed point, Dijkstra in float64: they differ by under 1e-5 relative (see
tests/sampler/test_reference.py).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from services.sampler.config import ClassRole, SamplerConfig

STEPS = {  # (along a row or column, diagonal) per SamplerConfig.distance_metric
    "opencv_l2": (float(np.float32(0.955)), float(np.float32(1.3693))),
    "quasi_euclidean": (1.0, float(np.sqrt(2.0))),
}
NEIGHBOURS = [(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1)]
_graphs: dict[tuple[int, int, tuple[float, float]], object] = {}


def grid_graph(height: int, width: int, steps: tuple[float, float]):
    """Sparse 8-connected grid, axial edges steps[0], diagonal edges steps[1]."""
    axial, diagonal = steps
    if (height, width, steps) not in _graphs:
        index = np.arange(height * width).reshape(height, width)
        rows, cols, weights = [], [], []
        for dv, du in NEIGHBOURS:
            src = index[max(0, -dv) : height - max(0, dv), max(0, -du) : width - max(0, du)]
            dst = index[max(0, dv) : height - max(0, -dv), max(0, du) : width - max(0, -du)]
            rows.append(src.ravel())
            cols.append(dst.ravel())
            weights.append(np.full(src.size, diagonal if dv and du else axial))
        n = height * width
        _graphs[(height, width, steps)] = coo_matrix(
            (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
        ).tocsr()
    return _graphs[(height, width, steps)]


def distance_to(target: np.ndarray, steps: tuple[float, float]) -> np.ndarray:
    """Chamfer distance from every pixel to the nearest True pixel of ``target``; inf if there is none."""
    sources = np.flatnonzero(target)
    if len(sources) == 0:
        return np.full(target.shape, np.inf)
    d = dijkstra(grid_graph(*target.shape, steps), directed=False, indices=sources, min_only=True)
    return d.reshape(target.shape)


def role_of(name: str | None, config: SamplerConfig) -> ClassRole:
    if name is None or name not in config.roles:
        return config.unknown_class_role
    return config.roles[name]


def neighbour_count(traversable: np.ndarray) -> np.ndarray:
    """k_i: traversable pixels among the 8 neighbours; outside the image counts as not traversable."""
    height, width = traversable.shape
    padded = np.zeros((height + 2, width + 2), bool)
    padded[1:-1, 1:-1] = traversable
    return sum(padded[1 + dv : 1 + dv + height, 1 + du : 1 + du + width].astype(int) for dv, du in NEIGHBOURS)


def utility(labels: np.ndarray, depth: np.ndarray, classes: list[str], config: SamplerConfig,
            z_range: tuple[float, float]) -> np.ndarray:
    """Eq. (1) in float64, term by term, for every pixel at once."""
    names = [classes[i] if i < len(classes) else None for i in range(256)]
    roles = [role_of(n, config) for n in names]
    role_name = np.array([r.role for r in roles])[labels]
    traversable = role_name == "traversable"
    valid = np.isfinite(depth) & (depth >= z_range[0]) & (depth <= z_range[1])
    z = np.where(valid, depth, 0.0).astype(np.float64)

    c_a = np.array([config.c_a if r.c_a is None else r.c_a for r in roles])[labels]
    neighbours = c_a * neighbour_count(traversable)

    steps = STEPS[config.distance_metric]
    penalty = np.zeros(labels.shape)
    for name in {names[c] for c in np.unique(labels) if roles[c].role == "obstacle"}:
        ids = [i for i in range(256) if names[i] == name and roles[i].role == "obstacle"]
        c_b = config.c_b_scale * (config.c_b if roles[ids[0]].c_b is None else roles[ids[0]].c_b)
        with np.errstate(divide="ignore", invalid="ignore"):  # 0 or NaN on the class itself, not traversable
            penalty += c_b / distance_to(np.isin(labels, ids), steps) ** 2

    interest = np.isin(labels, [i for i in range(256) if roles[i].is_interest])
    reward = np.exp(1 - config.c_c * distance_to(interest, steps)) if interest.any() else np.zeros(labels.shape)

    U = np.zeros(labels.shape)
    drive = traversable & valid
    U[drive] = np.maximum(neighbours - penalty + reward + config.c_d * z, 0.0)[drive]
    for i, role in enumerate(roles):
        fixed = config.baseline_value if role.role == "baseline" else 0.0 if role.role == "interest" else None
        if fixed is not None:
            U[(labels == i) & valid] = fixed if role.value is None else role.value
    return U


def probability(U: np.ndarray) -> np.ndarray:
    total = U.sum()
    return U / total if total > 0 else np.zeros_like(U)


def uniform(labels: np.ndarray, depth: np.ndarray, classes: list[str], config: SamplerConfig,
            z_range: tuple[float, float]) -> np.ndarray:
    names = [classes[i] if i < len(classes) else None for i in range(256)]
    traversable = np.isin(labels, [i for i in range(256) if role_of(names[i], config).role == "traversable"])
    valid = np.isfinite(depth) & (depth >= z_range[0]) & (depth <= z_range[1])
    return (traversable & valid).astype(float)
