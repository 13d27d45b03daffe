"""The compiled fast paths against the plain numpy code they replace, or against analytic answers."""

import numpy as np
from scipy.ndimage import minimum_filter

from sim_bridge import embree
from sim_bridge.config import NavSettings, VehicleSettings
from sim_bridge.height_grid import HeightGrid
from sim_bridge.metrics import VoxelSet, voxel_keys
from sim_bridge.vehicle import probe_moves

from .conftest import plates
from .test_sensors import analytic_ranges


def test_cast_into_takes_origins_and_limits_per_ray_and_only_writes_the_rays_it_casts(box):
    rng = np.random.default_rng(3)
    n = 203  # not a whole number of packets
    origins = np.column_stack([rng.uniform(-8, 8, (n, 2)), rng.uniform(0.1, 1.9, n)])
    dirs = rng.normal(size=(n, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    expected = np.array([analytic_ranges(o, d[None])[0] for o, d in zip(origins, dirs, strict=True)])
    limits = np.where(np.arange(n) % 3 == 0, expected * 0.5, 100.0).astype(np.float32)  # every third stops short
    ranges, faces = np.full(n, -7.0, np.float32), np.full(n, -7, np.int32)
    idx = np.arange(1, n)  # ray 0 stays as it was
    local = (origins - box._offset).astype(np.float32)
    embree.cast_into(box.scene.handle, local, dirs.astype(np.float32), limits, idx, ranges, faces)
    assert (ranges[0], faces[0]) == (-7.0, -7)
    hit = idx[np.arange(1, n) % 3 != 0]
    np.testing.assert_allclose(ranges[hit], expected[hit], atol=2e-4)
    np.testing.assert_array_equal(faces[hit] >= 0, np.isfinite(expected[hit]))
    short = idx[idx % 3 == 0]
    assert np.isinf(ranges[short]).all() and (faces[short] == -1).all()


def test_world_cast_from_one_origin_matches_a_ray_each():
    world = plates((5.0, -1.0, 1.0, 0.0, 2.0, "wall"))
    dirs = np.array([[1.0, 0.0, 0.0], [1.0, 0.1, 0.05], [-1.0, 0.0, 0.0]])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    one = world.cast(np.array([0.0, 0.0, 1.0]), dirs)
    each = world.cast(np.tile([0.0, 0.0, 1.0], (3, 1)), dirs)
    np.testing.assert_array_equal(one[0], each[0])
    np.testing.assert_allclose(one[0][:2], 5.0 / dirs[:2, 0], rtol=1e-6)
    assert (one[1] >= 0).tolist() == [True, True, False]


def test_height_grid_insert_and_ground_match_the_numpy_path():
    rng = np.random.default_rng(0)
    for window in (3, 4):
        grid = HeightGrid(NavSettings(window_m=10.0, ground_window=window), 0.3, (0.0, 0.0))
        points = np.column_stack([rng.uniform(-7, 7, (3000, 2)), rng.uniform(-1, 3, 3000)])
        grid.add(points, 0.5)
        zmin, zmax = np.full((grid.n, grid.n), np.inf, np.float32), np.full((grid.n, grid.n), -np.inf, np.float32)
        p = points[points[:, 2] <= 0.5 + grid.settings.overhang_clearance]
        cells = grid.to_index(p[:, :2])
        keep = grid.inside(cells)
        np.minimum.at(zmin, (cells[keep, 0], cells[keep, 1]), p[keep, 2].astype(np.float32))
        np.maximum.at(zmax, (cells[keep, 0], cells[keep, 1]), p[keep, 2].astype(np.float32))
        np.testing.assert_array_equal(grid.zmin, zmin)
        np.testing.assert_array_equal(grid.zmax, zmax)
        ground = minimum_filter(zmin, size=window, mode="constant", cval=np.inf)
        with np.errstate(invalid="ignore"):
            tall = np.isfinite(zmax) & (zmax - ground > grid.settings.obstacle_height)
        np.testing.assert_array_equal(grid.obstacles(), tall)


def test_dense_voxels_keep_points_beyond_the_bounds_as_keys():
    rng = np.random.default_rng(1)
    points = rng.uniform(-5, 5, (5000, 3))  # the grid spans the bounds and two voxels more
    dense = VoxelSet(np.array([[-2.0, -2.0, -2.0], [2.0, 2.0, 2.0]]))
    dense.add(points)
    ijk = np.floor(points / 0.5).astype(np.int64) - dense.lo
    inside = np.all((ijk >= 0) & (ijk < dense.grid.shape), axis=1)
    assert dense.keys == set(voxel_keys(points[~inside]).tolist()) and dense.keys
    assert len(dense) == len(np.unique(np.floor(points / 0.5), axis=0))


def test_probing_moves_together_gives_what_probing_each_alone_gives():
    from sim_bridge.worlds import make_world

    world = make_world("box", 0, size=20.0, interior_wall=True, mud=True)
    rng = np.random.default_rng(2)
    n = 300
    start = np.column_stack([rng.uniform(-9, 9, (n, 2)), np.zeros(n)])
    step = rng.choice([0.0, 0.2, 1.0, 4.0], n)[:, None] * rng.normal(size=(n, 2))
    together = probe_moves(world, start, start[:, :2] + step, VehicleSettings())
    alone = [probe_moves(world, start[i], start[i, :2] + step[i], VehicleSettings()) for i in range(n)]
    for field in ("ok", "z", "cls", "collided"):
        np.testing.assert_array_equal(getattr(together, field), [getattr(a, field)[0] for a in alone])
    assert together.collided.any() and together.ok.any() and not together.ok.all()
