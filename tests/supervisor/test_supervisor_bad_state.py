"""Saved state cannot poison a restart: a file that does not restore whole is moved aside, logged and
counted, and the supervisor starts from the newest good file, or a new mission when none is."""

import json
import logging

import pytest
from test_supervisor_node import Harness, run_mission_until_restart

from bench.mutations import damaged_copies
from services.supervisor.persistence import recent_paths, state_path
from services.supervisor.snapshot import to_state, to_state_parts


def saved_mission(tmp_path):
    """A mission stopped cleanly: the durable file holds all of it; returns the state it holds."""
    h = Harness(state_dir=tmp_path)
    run_mission_until_restart(h)
    h.node.close()
    h.bus.close()
    for path in recent_paths(tmp_path):
        path.unlink(missing_ok=True)
    return to_state(h.node.mission)


def aside(path):
    """The files ``path`` was moved aside to."""
    return sorted(path.parent.glob(f"{path.name}.bad-*"))


def start(tmp_path, caplog):
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="sge.supervisor"):
        return Harness(state_dir=tmp_path).node


def damaged(edit):
    """A text edit of a good file, made on its JSON (NaN and infinities written as JSON allows)."""
    def apply(text):
        state = json.loads(text)
        edit(state)
        return json.dumps(state)
    return apply


def robot_x(value):
    return damaged(lambda s: s["robot"].__setitem__(0, value))


BAD_TEXT = {
    "truncated": (lambda t: t[: len(t) // 2], "malformed"),
    "empty": (lambda t: "", "malformed"),
    "not utf-8": (lambda t: "\udcff", "malformed"),
    "not an object": (lambda t: "[1, 2, 3]", "malformed"),
    "version only": (lambda t: '{"version": 1}', "invalid"),
    "newer version": (lambda t: t.replace('"version": 1', '"version": 2', 1), "version"),
    "counter as text": (damaged(lambda s: s.update(goal_counter="7")), "invalid"),
    "counter as bool": (damaged(lambda s: s.update(visited=True)), "invalid"),
    "taboo as object": (damaged(lambda s: s.update(taboo={"centre": [0, 0, 0]})), "invalid"),
    "robot as text": (damaged(lambda s: s.update(robot="here")), "invalid"),
    "robot NaN": (robot_x(float("nan")), "invalid"),
    "robot infinite": (robot_x(float("inf")), "invalid"),
    "robot 2.6e188": (robot_x(2.6e188), "invalid"),
    "target 2.6e188": (damaged(lambda s: s["target"]["position"].__setitem__(0, 2.6e188)), "invalid"),
    "graph node 2.6e188": (damaged(lambda s: s["graph"]["positions"][0].__setitem__(1, 2.6e188)), "invalid"),
    "taboo centre NaN": (damaged(lambda s: s["taboo"]["entries"][0]["centre"].__setitem__(2, float("nan"))), "invalid"),
    "edge to no node": (damaged(lambda s: s["graph"]["edges"].append([0, 999, 1.0])), "invalid"),
    "voxels as floats": (damaged(lambda s: s["explored"]["voxels"].append([0.5, 0, 0])), "invalid"),
    "unknown state": (damaged(lambda s: s.update(state="dancing")), "invalid"),
    "relocating without a goal": (damaged(lambda s: s.update(active=None)), "invalid"),
    "clock 1e300": (damaged(lambda s: s.update(now=1e300)), "invalid"),
}


@pytest.mark.parametrize("case", BAD_TEXT)
def test_a_bad_durable_file_is_moved_aside_logged_and_counted_and_a_new_mission_starts(tmp_path, caplog, case):
    saved_mission(tmp_path)
    path = state_path(tmp_path)
    edit, reason = BAD_TEXT[case]
    bad = edit(path.read_text()).encode(errors="surrogateescape")
    path.write_bytes(bad)
    node = start(tmp_path, caplog)
    assert node.mission.goal_counter == 0 and node.counters[f"state_rejected.{reason}"] == 1
    assert not path.exists() and [p.read_bytes() for p in aside(path)] == [bad]
    (record,) = caplog.records
    assert record.levelno == logging.WARNING and str(path) in record.message and reason in record.message


def test_a_good_file_still_restores_exactly(tmp_path, caplog):
    before = saved_mission(tmp_path)
    node = start(tmp_path, caplog)
    assert to_state(node.mission) == before and node.counters["state_restored"] == 1
    assert not caplog.records and not aside(state_path(tmp_path))


def write_recent(tmp_path, edit):
    """A recent save a little later than the durable file, extending it (as the node writes them)."""
    h = Harness(state_dir=tmp_path)
    edit(h.node.mission)
    h.node.files.save(*to_state_parts(h.node.mission), durable=False)
    h.bus.close()
    return to_state(h.node.mission)


def test_a_truncated_durable_file_leaves_the_good_recent_file_to_restore(tmp_path, caplog):
    saved_mission(tmp_path)
    later = write_recent(tmp_path, lambda m: setattr(m, "now", m.now + 0.5))
    path = state_path(tmp_path)
    path.write_text(path.read_text()[:100])
    node = start(tmp_path, caplog)
    assert to_state(node.mission) == later and node.counters["state_rejected.malformed"] == 1
    assert len(aside(path)) == 1 and len(caplog.records) == 1


def test_a_truncated_recent_file_leaves_the_good_durable_file_to_restore(tmp_path, caplog):
    before = saved_mission(tmp_path)
    write_recent(tmp_path, lambda m: setattr(m, "now", m.now + 0.5))
    (recent,) = [p for p in recent_paths(tmp_path) if p.exists()]
    recent.write_text(recent.read_text()[:-10])
    node = start(tmp_path, caplog)
    assert to_state(node.mission) == before and node.counters["state_rejected.malformed"] == 1
    assert len(aside(recent)) == 1 and len(caplog.records) == 1


def test_an_invalid_newest_recent_file_falls_back_to_the_older_one(tmp_path, caplog):
    saved_mission(tmp_path)
    older = write_recent(tmp_path, lambda m: setattr(m, "now", m.now + 0.5))
    write_recent(tmp_path, lambda m: setattr(m, "now", m.now + 0.5))
    newest = max(recent_paths(tmp_path), key=lambda p: json.loads(p.read_text())["seq"])
    newest.write_text(robot_x(float("nan"))(newest.read_text()))
    node = start(tmp_path, caplog)
    assert to_state(node.mission) == older and node.counters["state_rejected.invalid"] == 1
    assert len(aside(newest)) == 1 and "robot" in caplog.records[0].message


def test_with_every_file_bad_a_new_mission_starts_and_its_own_files_restore(tmp_path, caplog):
    saved_mission(tmp_path)
    write_recent(tmp_path, lambda m: None)
    for path in [state_path(tmp_path), *recent_paths(tmp_path)]:
        path.write_text('{"version": 1, "now": ')
    h = Harness(state_dir=tmp_path)
    assert h.node.mission.goal_counter == 0 and h.node.counters["state_rejected.malformed"] == 3
    h.odom(0.0, 0.0)
    h.plan([5, 0, 0], ids=[1])
    before = to_state(h.node.mission)
    h.bus.close()
    node = start(tmp_path, caplog)
    assert to_state(node.mission) == before and not caplog.records


def test_no_truncation_or_bit_flip_of_the_state_file_stops_the_supervisor(tmp_path):
    saved_mission(tmp_path)
    path = state_path(tmp_path)
    good = path.read_bytes()
    for bad in damaged_copies(good, seed=3, truncations=40, flips=150):
        for stale in tmp_path.glob("*.bad-*"):
            stale.unlink()
        path.write_bytes(bad)
        node = Harness(state_dir=tmp_path).node  # restored or new, never an exception
        assert path.exists() or node.mission.goal_counter == 0


def test_an_unreadable_state_file_is_moved_aside_too(tmp_path, caplog):
    state_path(tmp_path).mkdir(parents=True)  # reading it fails with an OS error
    node = start(tmp_path, caplog)
    assert node.counters["state_rejected.unreadable"] == 1 and node.mission.goal_counter == 0
    assert len(aside(state_path(tmp_path))) == 1 and len(caplog.records) == 1
