import json

import numpy as np

from schemas.classes import CLASS_ID
from sim_bridge.config import LidarSettings, VehicleSettings
from sim_bridge.metrics import MetricsTracker, explorable_volume, reachable_cells
from sim_bridge.sensors import Lidar, base_matrix

from .conftest import plates, walled_world


def test_explored_volume_matches_a_hand_count_on_a_tiny_scene():
    # Two 1 x 1 m plates centred in voxel columns x = [2.0, 2.5) and [-2.5, -2.0), each spanning two
    # voxels in y ([0, 0.5), [0.5, 1)) and two in z ([0, 0.5), [0.5, 1)): 4 voxels per plate, 8 in all.
    world = plates((2.25, 0.02, 0.98, 0.02, 0.98, "wall"), (-2.25, 0.02, 0.98, 0.02, 0.98, "wall"))
    lidar = Lidar(LidarSettings())
    metrics = MetricsTracker("plates")
    for pose in (base_matrix(0.0, 0.5, 0.0, 0.0), base_matrix(0.0, 0.5, 0.0, 1.0), base_matrix(0.1, 0.45, 0.0, 0.0)):
        scan = lidar.scan(world, pose, np.random.default_rng(0))
        metrics.add_returns(scan.world)
    assert len(metrics.voxels) == 8
    assert metrics.explored_volume == 8 * 0.125


def test_turning_sums_the_headings_changes_across_the_wrap_and_in_place():
    metrics = MetricsTracker("none")
    for k, yaw in enumerate([3.0, -3.0, -3.0, 3.0]):  # twice 0.28 rad across +-pi, not 6 rad
        metrics.on_pose(0.1 * k, (0.0, 0.0, 0.0), yaw, 0.0, CLASS_ID["ground"])
    assert np.isclose(metrics.snapshot(1.0, 0, 0).turning, 2 * (2 * np.pi - 6.0))
    for k in range(1, 5):  # a quarter turn in place
        metrics.on_pose(1.0 + 0.1 * k, (0.0, 0.0, 0.0), 3.0 + k * np.pi / 8, 0.0, CLASS_ID["ground"])
    assert np.isclose(metrics.snapshot(2.0, 0, 0).turning, 2 * (2 * np.pi - 6.0) + np.pi / 2)


def test_distance_ignores_jitter_below_two_decimetres():
    metrics = MetricsTracker("none")
    rng = np.random.default_rng(1)
    t = 0.0
    for _ in range(200):  # standing still with 5 cm jitter
        t += 0.05
        metrics.on_pose(t, (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 0.0), 0.0, 0.0, CLASS_ID["ground"])
    snap = metrics.snapshot(t, 0, 0)
    assert snap.distance == 0.0 and snap.time == 0.0
    start = t
    for k in range(1, 101):  # then 10 m straight at 1 m/s, the second half on mud
        t += 0.1
        cls = CLASS_ID["ground"] if k <= 50 else CLASS_ID["mud"]
        metrics.on_pose(t, (0.1 * k, 0.0, 0.0), 0.0, 1.0, cls)
    snap = metrics.snapshot(t, 2, 1)
    assert 9.7 <= snap.distance <= 10.05
    assert abs(snap.time - (t - start - 0.2)) < 0.11  # clock starts at the first counted 0.2 m
    assert abs(snap.class_share["ground"] - 0.5) < 0.03 and abs(snap.class_share["mud"] - 0.5) < 0.03
    assert (snap.stuck_events, snap.collisions) == (2, 1)


def test_reachable_cells_stop_at_walls_and_skip_closed_rooms():
    world = walled_world(rooms=[(2.0, 2.0, 7.0, 7.0)])
    cells = reachable_cells(world, np.array([-5.0, -5.0, 0.0]), VehicleSettings())
    x, y = cells[:, 0], cells[:, 1]
    assert np.all(np.abs(x) < 10 - 0.3) and np.all(np.abs(y) < 10 - 0.3)  # footprint stays off the walls
    in_room = (x > 2) & (x < 7) & (y > 2) & (y < 7)
    assert not in_room.any()
    assert len(cells) > 0.7 * (19 * 19 - 25) / 0.25  # most of the open floor


def test_explorable_volume_is_cached_per_world(tmp_path, box):
    lidar, vehicle = LidarSettings(columns=180), VehicleSettings()
    first = explorable_volume(box, lidar, vehicle, tmp_path)
    files = list(tmp_path.glob("explorable_box_0_*.json"))
    assert len(files) == 1 and json.loads(files[0].read_text())["explorable_volume"] == first
    files[0].write_text(json.dumps({"explorable_volume": 123.0}))
    assert explorable_volume(box, lidar, vehicle, tmp_path) == 123.0  # read back, not recomputed
    # By hand: the 20 x 20 m floor is 40 x 40 voxel columns, the 2 m walls 4 x 40 columns of 4 voxels.
    # Both lie on voxel boundaries (z = 0, x, y = ±10), where returns within noise fill two layers, and
    # the boundary columns may add one at each end: at least one layer of each, at most two of 42.
    voxels = first / 0.125
    assert 40 * 40 + 4 * 40 * 4 <= voxels <= 2 * (42 * 42 + 4 * 42 * 4)


def test_dense_and_sparse_voxel_stores_count_alike():
    from sim_bridge.metrics import VoxelSet

    rng = np.random.default_rng(5)
    points = rng.uniform(-4, 4, (5000, 3))  # the grid covers the bounds and a 1 m margin: [-3, 3.5)
    points[:100] = np.round(points[:100] * 2) / 2  # on voxel boundaries
    dense, sparse = VoxelSet(np.array([[-2.0, -2.0, -2.0], [2.0, 2.0, 2.0]])), VoxelSet()
    for chunk in np.array_split(points, 7):
        dense.add(chunk)
        sparse.add(chunk)
    assert dense.grid is not None and len(dense.keys) > 0  # points beyond the bounds fall back to keys
    assert len(dense) == len(sparse) == len(np.unique(np.floor(points / 0.5), axis=0))


def test_explored_columns_hold_every_voxel_once(tmp_path):
    from sim_bridge.metrics import EXPLORED_FILE, VoxelSet

    rng = np.random.default_rng(6)
    points = rng.uniform(-4, 4, (3000, 3))
    dense, sparse = VoxelSet(np.array([[-2.0, -2.0, -2.0], [2.0, 2.0, 2.0]])), VoxelSet()
    dense.add(points)
    sparse.add(points)
    columns, counts = dense.columns()
    assert counts.sum() == len(dense)
    other_columns, other_counts = sparse.columns()
    assert (columns == other_columns).all() and (counts == other_counts).all()
    want = np.unique(np.floor(points[:, :2] / 0.5).astype(int), axis=0)
    assert (columns == want).all()
    metrics = MetricsTracker("random")
    metrics.voxels = dense
    metrics.write(tmp_path, metrics.snapshot(1.0, 0, 0))
    with np.load(tmp_path / EXPLORED_FILE) as data:
        assert (data["columns"] == columns).all() and data["counts"].sum() * 0.5**3 == metrics.explored_volume
