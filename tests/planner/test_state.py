import os

import numpy as np
import pytest

from schemas.regions import TabooRegions
from services.planner.core import Planner, PlannerParams
from services.planner.state import CorruptState, load_state, save_state


def small_planner(points) -> Planner:
    planner = Planner(PlannerParams(solution_limit=10, merge_radius=0))
    planner.set_robot(np.array([1.0, 2.0, 0.0]))
    planner.add_waypoints(np.array(points, dtype=float), np.array([0.3] * len(points)), stamp=4.0)
    planner.update_explored(0.5, np.array([[100, 100, 0]]), full=False)
    planner.solve()
    return planner


def test_state_round_trip(tmp_path):
    planner = small_planner([[5, 0, 0], [9, 0, 0], [0, 7, 0]])
    planner.remove([1])
    save_state(planner, tmp_path / "p.npz", {"seq": 3})
    restored = Planner(planner.params)
    assert load_state(restored, tmp_path / "p.npz") == {"seq": 3}
    assert [(w.id, w.point.tolist(), w.stamp) for w in restored.goals.waypoints()] == [
        (0, [5.0, 0.0, 0.0], 4.0), (2, [0.0, 7.0, 0.0], 4.0)
    ]
    assert restored.goals.next_id == 3 and restored.order == planner.order
    assert restored.explored.contains(np.array([[50.2, 50.2, 0.1]])).tolist() == [True]
    assert restored.explored.keys().tolist() == planner.explored.keys().tolist()
    np.testing.assert_array_equal(restored.goals.matrix.robot(), [1.0, 2.0, 0.0])


def test_taboo_list_round_trip_keeps_expired_entries(tmp_path):
    planner = small_planner([[5, 0, 0], [30, 0, 0]])
    planner.tick(20.0)
    planner.update_taboo(TabooRegions([[5.0, 0, 0], [50.0, 0, 0]], [1.0, 2.0], [30.0, 10.0]))
    save_state(planner, tmp_path / "p.npz")
    restored = Planner(planner.params)
    load_state(restored, tmp_path / "p.npz")
    for name in ("centres", "half_sizes", "expires"):
        np.testing.assert_array_equal(getattr(restored.taboo, name), getattr(planner.taboo, name))
    assert restored.now == 20.0 and restored.taboo.contains(np.array([[5.0, 0, 0], [50.0, 0, 0]]), 20.0).tolist() == [True, False]


def test_a_state_file_with_a_bad_taboo_list_leaves_the_planner_untouched(tmp_path):
    path = tmp_path / "p.npz"
    save_state(small_planner([[5, 0, 0]]), path)
    with np.load(path) as data:
        arrays = dict(data)
    arrays["taboo_half_sizes"] = np.ones(3)
    np.savez(path, **arrays)
    restored = Planner(PlannerParams())
    with pytest.raises(CorruptState, match="taboo_half_sizes: a float64 array of shape"):
        load_state(restored, path)
    assert len(restored.goals) == 0 and len(restored.explored) == 0


def test_a_failed_write_keeps_the_previous_state(tmp_path, monkeypatch):
    path = tmp_path / "p.npz"
    save_state(small_planner([[5, 0, 0]]), path)

    def crash(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError):
        save_state(small_planner([[5, 0, 0], [6, 6, 0]]), path)
    monkeypatch.undo()
    restored = Planner(PlannerParams())
    load_state(restored, path)
    assert len(restored.goals) == 1
