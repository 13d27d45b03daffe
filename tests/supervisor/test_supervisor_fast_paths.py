"""The explored set's packed keys and the two state files, against the plain implementations they replace."""

import json

import numpy as np
import pytest

from services.supervisor.config import SupervisorConfig
from services.supervisor.core import Supervisor
from services.supervisor.explored import ExploredRegion
from services.supervisor.persistence import CorruptState, StateFiles, encode_state, recent_paths, state_path
from services.supervisor.snapshot import to_state, to_state_parts


class PlainExplored:
    """The explored set as first written: a float64 norm on every point, np.unique on rows, a set of tuples."""

    def __init__(self, voxel_size, radius):
        self.voxel_size, self.radius, self.voxels = voxel_size, radius, set()

    def add_scan(self, points, robot):
        pts = np.asarray(points, dtype=np.float64)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        near = pts[np.linalg.norm(pts - robot, axis=1) <= self.radius]
        if len(near) == 0:
            return np.zeros((0, 3), dtype=np.int32)
        candidates = np.unique(np.floor(near / self.voxel_size).astype(np.int32), axis=0)
        fresh = [v for v in map(tuple, candidates.tolist()) if v not in self.voxels]
        self.voxels.update(fresh)
        return np.array(fresh, dtype=np.int32).reshape(-1, 3)


def scan_around(rng, robot, radius, count=4000, dtype=np.float32):
    """Points in a shell around the radius (many within rounding of it), far ones, and non-finite ones."""
    direction = rng.normal(size=(count, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    r = np.concatenate([rng.uniform(0, radius * 1.2, count // 2), radius + rng.normal(0, 1e-6, count - count // 2)])
    points = robot + direction * r[:, None]
    points[rng.random(count) < 0.01] = np.nan
    points[rng.random(count) < 0.01, 1] = np.inf
    return np.vstack([points, robot + rng.uniform(-50, 50, (200, 3))]).astype(dtype)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("seed", range(4))
def test_explored_updates_equal_the_plain_implementation(seed, dtype):
    rng = np.random.default_rng(seed)
    voxel, radius = float(rng.choice([0.25, 0.5, 1.0])), float(rng.uniform(1.0, 4.0))
    fast, plain = ExploredRegion(voxel, radius), PlainExplored(voxel, radius)
    robot = rng.uniform(-1e3, 1e3, 3)
    for _ in range(6):
        robot = robot + rng.normal(0, 1.0, 3)
        points = scan_around(rng, robot, radius, dtype=dtype)
        assert fast.add_scan(points, robot).tolist() == plain.add_scan(points, robot).tolist()
    assert len(fast) == len(plain.voxels)
    assert fast.array().tolist() == sorted(map(list, plain.voxels))


def test_voxels_beyond_the_packed_range_are_skipped_and_counted():
    sup = Supervisor(SupervisorConfig(voxel_size=1.0))
    far = np.array([[2.0e6, 0.5, 0.0], [2.0e6 + 0.5, 0.5, 0.0]])
    sup.observe_scan(1.0, far, np.array([2.0e6, 0.0, 0.0]))
    assert len(sup.mission.explored) == 0 and sup.counters["explored_out_of_range"] == 2


def test_the_state_json_is_the_state_and_survives_a_round_trip():
    region = ExploredRegion(0.5, 3.0)
    rng = np.random.default_rng(0)
    for _ in range(5):
        region.add_scan(rng.uniform(-3, 3, (300, 3)), np.zeros(3))
    assert json.loads(region.state_json()) == region.to_state()
    again = ExploredRegion.from_state(json.loads(region.state_json()))
    assert again.to_state() == region.to_state() and again.array().tolist() == region.array().tolist()
    listed_twice = {**region.to_state(), "voxels": region.to_state()["voxels"] * 2}  # an old file, sorted or not
    assert ExploredRegion.from_state(listed_twice).to_state() == region.to_state()


def test_the_state_file_text_equals_the_plain_encoding():
    sup = Supervisor(SupervisorConfig())
    sup.observe_odom(1.0, np.zeros(3))
    sup.observe_scan(1.0, np.random.default_rng(1).uniform(-3, 3, (500, 3)), None)
    plain = json.dumps({"version": 1, **to_state(sup.mission)})
    assert json.loads(encode_state(*to_state_parts(sup.mission))) == json.loads(plain)


def saved(files, t):
    sup = Supervisor(SupervisorConfig())
    sup.observe_odom(t, np.array([t, 0.0, 0.0]))
    return sup, to_state_parts(sup.mission)


def test_recent_saves_extend_the_durable_file_until_it_changes(tmp_path):
    files = StateFiles(tmp_path)
    first, parts = saved(files, 1.0)
    files.save(*parts, durable=True)
    durable_text = state_path(tmp_path).read_text()
    later, parts = saved(files, 2.0)
    files.save(*parts, durable=False)
    assert state_path(tmp_path).read_text() == durable_text  # a periodic save leaves the durable file alone
    assert StateFiles(tmp_path).load() == json.loads(json.dumps(to_state(later.mission)))
    newest, parts = saved(files, 3.0)
    files.save(*parts, durable=True)  # the recent file now extends an older durable state: not used
    assert StateFiles(tmp_path).load()["now"] == 3.0


def test_an_unreadable_recent_file_falls_back_to_the_durable_one(tmp_path):
    files = StateFiles(tmp_path)
    files.save(*saved(files, 1.0)[1], durable=True)
    for path in recent_paths(tmp_path):
        path.write_text('{"version": 1, "base": ')  # cut short by a power loss
    loader = StateFiles(tmp_path)
    assert loader.load()["now"] == 1.0
    assert [(r.path, r.error.reason) for r in loader.rejected] == [(p, "malformed") for p in recent_paths(tmp_path)]
    state_path(tmp_path).write_text("")
    loader = StateFiles(tmp_path)
    assert loader.load() is None and isinstance(loader.rejected[0].error, CorruptState)


def test_before_any_durable_save_the_recent_file_is_the_state(tmp_path):
    files = StateFiles(tmp_path)
    files.save(*saved(files, 4.0)[1], durable=False)
    assert not state_path(tmp_path).exists() and StateFiles(tmp_path).load()["now"] == 4.0


def test_the_node_writes_durably_on_decisions_and_periodically_otherwise(tmp_path):
    from test_supervisor_node import Harness

    h = Harness(state_dir=tmp_path, persist_period_s=1.0)
    h.odom(0.0, 0.0)  # the first graph node: a durable save
    durable_text = state_path(tmp_path).read_text()
    for t in np.arange(0.1, 5.05, 0.1):
        h.odom(float(t), 0.0)
    assert state_path(tmp_path).read_text() == durable_text
    recent = max((json.loads(p.read_text()) for p in recent_paths(tmp_path)), key=lambda r: r["seq"])["now"]
    assert 4.0 <= recent <= 5.0  # at most persist_period_s behind
    h.bus.close()
    h.start(state_dir=tmp_path)
    assert h.node.mission.now == recent
    h.plan([5, 0, 0], ids=[1])  # a goal is sent
    assert json.loads(state_path(tmp_path).read_text())["goal_counter"] == 1
