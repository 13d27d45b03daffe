"""The fast path against the plain one: the lazy classification (cells around the candidates only)
against the full-grid one on random scenes (the packed explored set: tests/foundation/test_regions.py)."""

import numpy as np
import pytest
from validator_scenes import surface, with_box

from services.validator.config import TraversabilitySettings
from services.validator.traversability import OK, TraversabilityMap


def random_scene(rng: np.random.Generator, extent: float) -> np.ndarray:
    """Rolling terrain with steep bumps, boxes of many heights, sparse gaps, a few far returns."""
    a, b, c = rng.uniform(0.05, 0.6, 3)
    phase = rng.uniform(0, 2 * np.pi, 2)
    ground = surface(lambda x, y: a * np.sin(b * x + phase[0]) + c * np.cos(1.7 * b * y + phase[1]), extent, step=0.2)
    for _ in range(rng.integers(2, 8)):
        cx, cy = rng.uniform(-extent + 2, extent - 2, 2)
        ground = with_box(ground, cx, cy, rng.uniform(0.3, 2.5), rng.uniform(0.05, 1.2), step=0.1)
    keep = rng.random(len(ground)) > rng.uniform(0.0, 0.7)  # the gaps between rings
    noise = rng.normal(0.0, rng.uniform(0.0, 0.05), (keep.sum(), 3))
    return np.vstack([ground[keep] + noise, rng.uniform(-25, 25, (20, 3))])


def random_settings(rng: np.random.Generator) -> TraversabilitySettings:
    return TraversabilitySettings(
        cell_size=float(rng.choice([0.2, 0.25, 0.3])),
        window_size=float(rng.choice([12.0, 20.0])),
        obstacle_height=float(rng.uniform(0.05, 0.3)),
        max_slope_deg=float(rng.uniform(8.0, 35.0)),
        ground_radius=float(rng.uniform(0.5, 2.0)),
        slope_baseline=float(rng.uniform(0.2, 1.0)),
        robot_radius=float(rng.uniform(0.0, 0.8)),
        unobserved=str(rng.choice(["accept", "reject"])),
    )


def candidates(rng: np.random.Generator, m: TraversabilityMap, robot: np.ndarray, count: int) -> np.ndarray:
    """Points on observed cells (at and off their height), across the window, at and beyond its edges."""
    centres = (np.argwhere(np.isfinite(m.zmin)) + m.origin + 0.5) * m.settings.cell_size
    picked = centres[rng.integers(0, len(centres), count)] if len(centres) else np.zeros((0, 2))
    cells = m.cells_of(picked) if len(picked) else np.zeros((0, 2), dtype=np.int64)
    z = m.zmin[cells[:, 0], cells[:, 1]] + rng.choice([0.0, 0.1, 0.5], len(cells))
    half = m.settings.window_size / 2
    spread = robot[:2] + rng.uniform(-half - 2, half + 2, (count, 2))
    edge = robot[:2] + rng.choice([-1, 1], (count, 2)) * (half + rng.uniform(-0.6, 0.6, (count, 2)))
    others = np.column_stack([np.vstack([spread, edge]), rng.normal(0, 0.3, 2 * count)])
    return np.vstack([np.column_stack([picked, z]), others])


@pytest.mark.parametrize("seed", range(12))
def test_lazy_classification_equals_the_full_grid(seed):
    rng = np.random.default_rng(seed)
    m = TraversabilityMap(random_settings(rng))
    robot = np.zeros(3)
    reasons = []
    for _ in range(3):  # the window moves between scans
        m.insert(random_scene(rng, extent=m.settings.window_size / 2 + 2) + np.r_[robot[:2], 0.0], robot)
        points = candidates(rng, m, robot, 150)
        lazy = m.classify(points)
        assert lazy.tolist() == m.classify_full(points).tolist()
        cells = m.cells_of(points[:, :2])  # the flags themselves: "obstacle" hides "slope" in the reasons
        for lazy_flags, full_flags in zip(m.near_lazy(cells), m.near_full(cells), strict=True):
            assert lazy_flags.tolist() == full_flags.tolist()
        reasons += lazy.tolist()
        robot = robot + np.r_[rng.uniform(-3, 3, 2), 0.0]
    assert len(set(reasons)) >= 2  # the scenes exercise more than one verdict


def test_random_scenes_cover_every_reason():
    seen = set()
    for seed in range(12):
        rng = np.random.default_rng(seed)
        m = TraversabilityMap(random_settings(rng))
        m.insert(random_scene(rng, extent=m.settings.window_size / 2 + 2), np.zeros(3))
        seen |= set(m.classify(candidates(rng, m, np.zeros(3), 150)).tolist())
    assert seen >= {OK, "obstacle", "slope", "off_ground"}


def test_lazy_layers_are_read_where_the_full_grid_has_them():
    """A candidate whose disc is only partly inside the window sees the obstacles on the inside part."""
    m = TraversabilityMap(TraversabilitySettings(window_size=10.0, robot_radius=0.5))
    ground = surface(lambda x, y: np.zeros_like(x), extent=6.0)
    m.insert(with_box(ground, 4.9, 0.0, 0.3, 0.5), np.zeros(3))
    edge = np.array([[5.1, 0.0, 0.0], [5.6, 0.0, 0.0], [-5.1, 0.0, 0.0]])
    assert m.classify(edge).tolist() == m.classify_full(edge).tolist() == ["obstacle", "", ""]


def cell_centres(height, extent=5.0, cell=0.25):
    """One return at the centre of every cell, so zmin = zmax = ``height(x, y)`` per cell."""
    a = (np.arange(-extent / cell, extent / cell) + 0.5) * cell
    x, y = (g.ravel() for g in np.meshgrid(a, a))
    return np.stack([x, y, height(x, y)], axis=1)


@pytest.mark.parametrize(("excess", "obstacle"), [(1e-9, True), (-1e-9, False)])
def test_obstacle_rule_on_a_knife_edge(excess, obstacle):
    """A step exactly the obstacle threshold above the ground the cone allows one cell away, +- 1e-9 m."""
    tan = np.tan(np.radians(20.0))
    threshold = 0.15 + tan * 0.25 * np.sqrt(2.0)
    step = threshold + tan * 0.25 + excess
    m = TraversabilityMap(TraversabilitySettings(robot_radius=0.0, max_slope_deg=20.0, obstacle_height=0.15))
    m.insert(cell_centres(lambda x, y: np.where(x > 0, step, 0.0)), np.zeros(3))
    cells = m.cells_of(np.array([[0.125, 0.125], [0.375, 0.125]]))
    assert m.near_lazy(cells)[0].tolist() == m.near_full(cells)[0].tolist() == [obstacle, False]


@pytest.mark.parametrize(("factor", "steep"), [(1 + 1e-9, True), (1 - 1e-9, False)])
def test_slope_rule_on_a_knife_edge(factor, steep):
    rise = np.tan(np.radians(20.0)) * factor
    m = TraversabilityMap(TraversabilitySettings(robot_radius=0.0, max_slope_deg=20.0))
    m.insert(cell_centres(lambda x, y: rise * x), np.zeros(3))
    cells = m.cells_of(np.array([[1.125, 0.125]]))
    assert m.near_lazy(cells)[1].tolist() == m.near_full(cells)[1].tolist() == [steep]
