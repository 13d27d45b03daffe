"""Saved state cannot poison a restart: a state file that does not restore whole is moved aside, logged
and counted, and the planner starts empty and goes on; a good file still restores exactly."""

import io
import json
import logging

import numpy as np
import pytest

from bench.mutations import damaged_copies
from tests.planner.test_node import Driver, mission_phase_one, snapshot


def saved_mission(tmp_path):
    """A planner killed mid-mission; returns its state and the file it left."""
    d = Driver(tmp_path)
    mission_phase_one(d)
    d.node.bus.close()
    return snapshot(d.node), tmp_path / "planner.npz"


def arrays_of(path) -> dict:
    with np.load(path) as data:
        return dict(data)


def npz(arrays: dict) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    return buf.getvalue()


def edited(edit):
    """The file with ``edit`` applied to its arrays and its meta data (a dict)."""
    def apply(good: bytes) -> bytes:
        arrays = arrays_of(io.BytesIO(good))
        meta = json.loads(str(arrays["meta"]))
        edit(arrays, meta)
        arrays["meta"] = np.array(json.dumps(meta))
        return npz(arrays)
    return apply


def point_x(value):
    def edit(arrays, meta):
        arrays["points"][0, 0] = value
    return edited(edit)


BAD_FILES = {
    "truncated": (lambda b: b[: len(b) // 2], "malformed"),
    "empty": (lambda b: b"", "malformed"),
    "garbage": (lambda b: b"not a state file", "malformed"),
    "garbage zip": (lambda b: b"PK\x03\x04" + bytes(range(256)) * 4, "malformed"),
    "missing key": (edited(lambda a, m: a.pop("utility")), "invalid"),
    "missing meta": (lambda b: npz({k: v for k, v in arrays_of(io.BytesIO(b)).items() if k != "meta"}), "malformed"),
    "version only": (lambda b: npz({"meta": np.array('{"version": 1}')}), "invalid"),
    "newer version": (edited(lambda a, m: m.update(version=2)), "version"),
    "point NaN": (point_x(np.nan), "invalid"),
    "point infinite": (point_x(np.inf), "invalid"),
    "point 2.6e188": (point_x(2.6e188), "invalid"),
    "ids as floats": (edited(lambda a, m: a.update(ids=a["ids"].astype(float))), "invalid"),
    "repeated ids": (edited(lambda a, m: a["ids"].__setitem__(1, a["ids"][0])), "invalid"),
    "stamps too few": (edited(lambda a, m: a.update(stamps=a["stamps"][1:])), "invalid"),
    "taboo centre NaN": (edited(lambda a, m: a["taboo_centres"].__setitem__((0, 1), np.nan)), "invalid"),
    "clock as text": (edited(lambda a, m: m.update(now="3.5")), "invalid"),
    "robot 2.6e188": (edited(lambda a, m: m["robot"].__setitem__(0, 2.6e188)), "invalid"),
    "order of text": (edited(lambda a, m: m["order"].append("7")), "invalid"),
    "negative plan seq": (edited(lambda a, m: m["extra"].update(seq=-1)), "invalid"),
}


@pytest.mark.parametrize("case", BAD_FILES)
def test_a_bad_state_file_is_moved_aside_logged_and_counted_and_the_planner_starts_empty(tmp_path, caplog, case):
    _, path = saved_mission(tmp_path)
    damage, reason = BAD_FILES[case]
    bad = damage(path.read_bytes())
    path.write_bytes(bad)
    with caplog.at_level(logging.WARNING, logger="sge.planner"):
        d = Driver(tmp_path)
    assert d.node.counters[f"state_rejected.{reason}"] == 1 and len(d.node.planner.goals) == 0 and not d.plans
    (moved,) = tmp_path.glob("planner.npz.bad-*")
    assert moved.read_bytes() == bad and not path.exists()
    (record,) = caplog.records
    assert record.levelno == logging.WARNING and str(path) in record.message and reason in record.message
    d.odom(0.0, 0, 0)  # and it goes on: plans, and saves a good file
    d.waypoints(1.0, [[3, 0, 0], [9, 0, 0]])
    assert sorted(d.plans[-1].ids.tolist()) == [0, 1] and path.exists()


def test_a_good_file_still_restores_exactly(tmp_path, caplog):
    before, path = saved_mission(tmp_path)
    with caplog.at_level(logging.WARNING, logger="sge.planner"):
        d = Driver(tmp_path)
    assert snapshot(d.node) == before and d.node.counters["state_restored"] == 1
    assert not caplog.records and not list(tmp_path.glob("*.bad-*"))


def test_a_waypoint_at_2_6e188_no_longer_reaches_the_solver_after_a_restart(tmp_path):
    _, path = saved_mission(tmp_path)
    path.write_bytes(point_x(2.6e188)(path.read_bytes()))
    d = Driver(tmp_path)
    d.odom(10.0, 0, 0)
    d.waypoints(11.0, [[3, 0, 0], [9, 4, 0], [-5, 2, 0]])
    assert d.node.counters["state_rejected.invalid"] == 1 and d.node.counters["cold_starts"] >= 1
    assert np.abs(d.plans[-1].points).max() < 10
    restarted = Driver(tmp_path)
    assert snapshot(restarted.node) == snapshot(d.node)


def test_no_truncation_or_bit_flip_of_the_state_file_stops_the_planner(tmp_path):
    _, path = saved_mission(tmp_path)
    good = path.read_bytes()
    for bad in damaged_copies(good, seed=5, truncations=30, flips=100):
        for stale in tmp_path.glob("*.bad-*"):
            stale.unlink()
        path.write_bytes(bad)
        node = Driver(tmp_path).node  # restored or empty, never an exception
        assert path.exists() or len(node.planner.goals) == 0


def test_an_unreadable_state_file_is_moved_aside_too(tmp_path):
    (tmp_path / "planner.npz").mkdir()  # reading it fails with an OS error
    d = Driver(tmp_path)
    assert d.node.counters["state_rejected.unreadable"] == 1 and len(list(tmp_path.glob("planner.npz.bad-*"))) == 1
