import numpy as np
import pytest

from services.planner.distance import DistanceMatrix, full_matrix


def test_incremental_matrix_equals_full_recomputation(rng):
    matrix = DistanceMatrix(capacity=8)  # small on purpose: it must grow when asked for more
    live: dict[int, np.ndarray] = {}
    matrix.set_robot(rng.uniform(-10, 10, 3))
    for _ in range(300):
        action = rng.uniform()
        if action < 0.55 or not live:
            point = rng.uniform(-50, 50, 3)
            live[matrix.add(point)] = point
        elif action < 0.9:
            slot = int(rng.choice(list(live)))
            matrix.remove(slot)
            del live[slot]
        else:
            matrix.set_robot(rng.uniform(-50, 50, 3))
        slots = list(live)
        rng.shuffle(slots)
        expected = full_matrix(matrix.robot(), np.array([live[s] for s in slots]))
        np.testing.assert_allclose(matrix.sub(slots), expected, atol=1e-12)
    assert matrix.capacity >= 8


def test_updates_only_touch_the_changed_rows(rng):
    matrix = DistanceMatrix(capacity=100)
    matrix.set_robot(np.zeros(3))
    slots = [matrix.add(rng.uniform(0, 10, 3)) for _ in range(40)]
    before = matrix.computed
    matrix.add(rng.uniform(0, 10, 3))  # its row: the robot, 40 waypoints and itself
    assert matrix.computed - before == 42
    before = matrix.computed
    matrix.remove(slots[3])  # nothing to compute, its row and column are cleared
    assert matrix.computed == before
    matrix.set_robot(np.ones(3))  # the robot's row: itself and 40 waypoints
    assert matrix.computed - before == 41


def test_removed_slot_is_reused_and_unknown_slot_refused(rng):
    matrix = DistanceMatrix(capacity=4)
    a = matrix.add(np.zeros(3))
    matrix.add(np.ones(3))
    matrix.remove(a)
    assert matrix.add(np.full(3, 2.0)) == a
    with pytest.raises(KeyError):
        matrix.remove(3)
    with pytest.raises(KeyError):
        matrix.remove(0)  # the robot is not a waypoint
