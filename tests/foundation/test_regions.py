"""The explored and taboo mirrors (schemas/regions.py) that the planner and the validator check points against."""

import warnings

import numpy as np
import pytest

from schemas.regions import ExploredVoxels, TabooRegions
from schemas.voxels import OFFSET, pack, unpack


def test_voxel_keys_round_trip():
    voxels = np.random.default_rng(1234).integers(-(2**20), 2**20, size=(500, 3))
    np.testing.assert_array_equal(unpack(pack(voxels)), voxels)
    assert len(set(pack(voxels).tolist())) == len({tuple(v) for v in voxels.tolist()})


def test_explored_membership_and_full_replacement():
    region = ExploredVoxels()
    region.update(0.5, np.array([[0, 0, 0], [-1, 2, 0]]), full=False)
    inside = region.contains(np.array([[0.2, 0.4, 0.1], [-0.1, 1.2, 0.3], [0.6, 0.0, 0.0]]))
    assert inside.tolist() == [True, True, False]
    region.update(0.5, np.array([[1, 0, 0]]), full=True)
    assert region.contains(np.array([[0.2, 0.4, 0.1], [0.6, 0.0, 0.0]])).tolist() == [False, True]


def test_a_new_voxel_size_starts_the_set_afresh():
    region = ExploredVoxels()
    region.update(1.0, np.array([[0, 0, 0]]), full=False)
    region.update(2.0, np.array([[5, 0, 0]]), full=False)
    assert len(region) == 1 and region.contains(np.array([[0.5, 0.5, 0.5], [10.5, 0.5, 0.5]])).tolist() == [False, True]


def test_z_tolerance_reads_the_voxels_above_and_below():
    e = ExploredVoxels()
    e.update(1.0, np.array([[0, 0, 0], [5, 5, -1]]), full=False)
    e.update(1.0, np.array([[2, 0, 0]]), full=False)
    points = np.array([[0.5, 0.5, 0.5], [2.2, 0.9, 0.1], [5.5, 5.5, 0.2], [5.5, 5.5, 0.5], [3.5, 0.5, 0.5]])
    assert e.contains(points, z_tolerance=0.3).tolist() == [True, True, True, False, False]  # 0.2 is within 0.3 of z=-1
    assert e.contains(points).tolist() == [True, True, False, False, False]  # no tolerance: the point's voxel only
    e.update(1.0, np.array([[3, 0, 0]]), full=True)
    assert e.contains(points, z_tolerance=0.3).tolist() == [False, False, False, False, True]


@pytest.mark.parametrize("seed", range(3))
def test_explored_lookup_equals_a_set_of_tuples(seed):
    rng = np.random.default_rng(seed)
    size, tolerance = float(rng.choice([0.5, 1.0])), 0.3
    voxels = rng.integers(-6, 6, (300, 3), dtype=np.int32)
    explored = ExploredVoxels()
    explored.update(size, voxels[:200], full=True)
    explored.update(size, voxels[200:], full=False)
    plain = set(map(tuple, voxels.tolist()))
    points = rng.uniform(-6 * size, 6 * size, (2000, 3))
    expected = [
        any(tuple(np.floor((p + [0.0, 0.0, dz]) / size).astype(np.int64).tolist()) in plain for dz in (0.0, -tolerance, tolerance))
        for p in points
    ]
    assert explored.contains(points, tolerance).tolist() == expected and len(explored) == len(plain)


def test_voxels_that_cannot_be_packed_are_never_held():
    e = ExploredVoxels()
    e.update(1.0, np.array([[-OFFSET, 0, 0], [OFFSET - 1, 0, 0], [OFFSET, 0, 0], [0, -OFFSET - 1, 0]]), full=False)
    assert len(e) == 2  # the packable range is [-2^20, 2^20) on every axis
    np.testing.assert_array_equal(unpack(e.keys()), [[-OFFSET, 0, 0], [OFFSET - 1, 0, 0]])
    assert e.contains(np.array([[-OFFSET + 0.5, 0.5, 0.5], [OFFSET - 0.5, 0.5, 0.5]])).tolist() == [True, True]


def test_a_point_beyond_the_packed_range_is_never_inside():
    e = ExploredVoxels()
    e.update(1.0, np.array([[OFFSET - 1, 0, 0], [-OFFSET, 0, 0], [0, 0, 0]]), full=False)
    far = np.array([[2e6, 0.5, 0.5], [-2e6, 0.5, 0.5], [1e300, 0.5, 0.5], [np.nan, 0.5, 0.5], [np.inf, 0.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no invalid-cast warning for the non-finite ones either
        assert e.contains(far, z_tolerance=0.3).tolist() == [False] * 5
    assert not ExploredVoxels().contains(np.zeros((2, 3))).any()  # nothing received yet


def test_explored_keys_restore_the_same_set():
    e = ExploredVoxels()
    e.update(0.5, np.array([[3, -2, 1], [-7, 0, 0], [3, -2, 1]]), full=False)
    again = ExploredVoxels(e.voxel_size, e.keys())
    assert again.keys().tolist() == e.keys().tolist() == sorted(e.keys().tolist()) and len(again) == 2


def test_taboo_point_in_cube_and_expiry():
    taboo = TabooRegions()
    taboo.replace([[10.0, 0, 0]], [2.0], [100.0])
    points = np.array([[11.9, 1.9, -1.9], [12.0, 2.0, 2.0], [12.1, 0, 0], [0, 0, 0]])
    assert taboo.contains(points, now=50.0).tolist() == [True, True, False, False]  # faces count as inside
    assert not taboo.contains(points, now=100.0).any()  # expired


def test_taboo_sphere_cube_intersection():
    t = TabooRegions([[0, 0, 0]], [2.0], [100.0])
    points = np.array(
        [
            [0.5, 0.5, 0.0],  # inside the cube
            [2.9, 0.0, 0.0],  # 0.9 m from a face
            [3.1, 0.0, 0.0],  # 1.1 m from a face
            [2.6, 2.6, 0.0],  # 0.85 m from an edge
            [2.8, 2.8, 0.0],  # 1.13 m from an edge
            [2.5, 2.5, 2.5],  # 0.87 m from a corner
            [2.6, 2.6, 2.6],  # 1.04 m from a corner
        ]
    )
    assert t.contains(points, now=0.0, radius=1.0).tolist() == [True, True, False, True, False, True, False]
    assert t.contains(points, now=0.0).tolist() == [True, False, False, False, False, False, False]


def test_radius_zero_is_the_limit_of_the_sphere_test():
    rng = np.random.default_rng(3)
    t = TabooRegions(rng.uniform(-10, 10, (6, 3)), rng.uniform(0.5, 3, 6), np.full(6, 10.0))
    points = rng.uniform(-12, 12, (3000, 3))
    assert (t.contains(points, 0.0) == t.contains(points, 0.0, radius=1e-12)).all()


def test_expired_entries_are_ignored_and_kept():
    t = TabooRegions([[0, 0, 0], [10, 0, 0]], [2.0, 2.0], [50.0, 80.0])
    points = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    assert t.contains(points, 49.9, 1.0).tolist() == [True, True]
    assert t.contains(points, 50.0, 1.0).tolist() == [False, True]
    assert t.contains(points, 80.0, 1.0).tolist() == [False, False]
    assert len(t) == 2 and t.contains(points, 49.9, 1.0).tolist() == [True, True]  # a lookup changes nothing


def test_taboo_list_with_lengths_that_differ_is_refused_whole():
    t = TabooRegions([[1.0, 2.0, 3.0]], [1.0], [9.0])
    with pytest.raises(ValueError, match="1 centres, 2 half sizes, 1 expiries"):
        t.replace([[0, 0, 0]], [1.0, 2.0], [5.0])
    assert t.centres.tolist() == [[1.0, 2.0, 3.0]] and t.half_sizes.tolist() == [1.0] and t.expires.tolist() == [9.0]
    with pytest.raises(ValueError):
        TabooRegions(np.zeros((2, 3)), [1.0, 1.0], [])


def test_taboo_copies_what_it_is_given():
    centres = np.zeros((1, 3))
    t = TabooRegions(centres, [1.0], [5.0])
    centres[0, 0] = 100.0
    assert t.contains(np.zeros((1, 3)), 0.0).tolist() == [True]
