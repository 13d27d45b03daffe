"""A simulator saved after a step and restored into a fresh one goes on exactly as the first would;
files that do not restore whole are refused, and a refused file leaves the fresh simulator as built."""

import pickle

import numpy as np
import pytest

from bench.mutations import damaged_copies
from schemas import NavGoal, Vector3
from schemas.codec import encode
from sge.state_files import CorruptState
from sim_bridge.sim import Simulator
from sim_bridge.state import StepState
from sim_bridge.worlds import make_world

from .conftest import sim_config


@pytest.fixture(scope="module")
def world():
    return make_world("box", 0, size=20.0, interior_wall=True)


def simulator(tmp_path, world, seed=3) -> Simulator:
    config = sim_config(tmp_path, seed=seed, camera_enabled=True, camera={"width": 32, "height": 24})
    return Simulator(config, world)


def steps(sim: Simulator, n: int, state: StepState | None = None) -> list[bytes]:
    """What ``n`` steps publish, encoded; saved after each step when ``state`` is given."""
    out = []
    for _ in range(n):
        out += [encode(msg) for _, msg in sim.step()]
        if state is not None:
            state.save(sim)
    return out


def driven(tmp_path, world, n=60) -> tuple[Simulator, StepState]:
    sim, state = simulator(tmp_path, world), StepState(tmp_path / "state")
    sim.on_goal(NavGoal(goal_id=1, position=Vector3(x=4.0, y=-3.0)))
    steps(sim, n, state)
    return sim, state


def test_a_restored_simulator_publishes_what_the_saved_one_would_have(tmp_path, world):
    sim, state = driven(tmp_path, world)
    fresh = simulator(tmp_path, world)
    resumed = StepState(state.folder).restore(fresh)
    assert (resumed.time, resumed.steps) == (sim.time, sim.steps) and resumed.steps == 60
    assert fresh.metrics.trajectory == sim.metrics.trajectory
    assert fresh.snapshot() == sim.snapshot()
    assert steps(fresh, 40) == steps(sim, 40)
    assert fresh.metrics.trajectory == sim.metrics.trajectory


def test_a_restored_simulator_saves_on_where_its_predecessor_stopped(tmp_path, world):
    sim, state = driven(tmp_path, world)
    first = simulator(tmp_path, world)
    again = StepState(state.folder)
    again.restore(first)
    steps(first, 30, again)
    second = simulator(tmp_path, world)
    StepState(state.folder).restore(second)
    steps(sim, 30)
    assert second.metrics.trajectory == sim.metrics.trajectory and second.snapshot() == sim.snapshot()


def test_a_journal_written_past_its_state_is_cut_back_to_it(tmp_path, world):
    sim, state = driven(tmp_path, world)
    saved, rows = state.state_path.read_bytes(), list(sim.metrics.trajectory)
    steps(sim, 5, state)  # a kill between the journal's write and the state's
    state.state_path.write_bytes(saved)
    fresh = simulator(tmp_path, world)
    assert StepState(state.folder).restore(fresh).steps == 60
    assert fresh.metrics.trajectory == rows


def test_another_worlds_or_seeds_state_starts_a_new_journal(tmp_path, world):
    _, state = driven(tmp_path, world)
    other = simulator(tmp_path, world, seed=4)
    assert StepState(state.folder).restore(other) is None
    assert other.time == 0.0 and not state.journal_path.exists()


def unchanged(sim: Simulator, built: Simulator) -> bool:
    return (sim.time, sim.metrics.trajectory, sim.snapshot()) == (0.0, built.metrics.trajectory, built.snapshot()) \
        and sim.camera_rng.bit_generator.state == built.camera_rng.bit_generator.state


@pytest.mark.parametrize("damaged_file", ["state_path", "journal_path"])
def test_a_damaged_or_cut_file_is_refused_and_leaves_the_simulator_as_built(tmp_path, world, damaged_file):
    _, state = driven(tmp_path, world)
    path = getattr(state, damaged_file)
    good, built = path.read_bytes(), simulator(tmp_path, world)
    for damaged in [good[:-1], *damaged_copies(good, seed=5, truncations=12, flips=24)]:
        path.write_bytes(damaged)
        fresh = simulator(tmp_path, world)
        with pytest.raises(CorruptState):
            StepState(state.folder).restore(fresh)
        assert unchanged(fresh, built)


def test_a_state_file_cannot_name_code_to_run(tmp_path, world):
    """A well-formed file (its checksum right) whose pickle calls os.system is refused before it runs."""
    import struct
    import zlib

    from sim_bridge import state as state_module

    class Evil:
        def __reduce__(self):
            return (__import__("os").system, (f"touch {tmp_path / 'ran'}",))

    body = pickle.dumps({"version": 1, "world": "box", "seed": 3, "journal": 0, "sim": Evil()})
    folder = tmp_path / "state"
    folder.mkdir()
    header = struct.pack("<8sI", state_module.MAGIC, zlib.crc32(body))
    (folder / state_module.STATE_FILE).write_bytes(header + body)
    with pytest.raises(CorruptState, match="not part of a simulator's state"):
        StepState(folder).restore(simulator(tmp_path, world))
    assert not (tmp_path / "ran").exists()


def test_a_non_finite_vehicle_state_is_refused(tmp_path, world):
    sim, _ = driven(tmp_path, world)
    sim.vehicle.state.x = np.nan
    state = StepState(tmp_path / "nan")
    state.save(sim)
    with pytest.raises(CorruptState, match="not finite"):
        StepState(state.folder).restore(simulator(tmp_path, world))
