"""The snapshot saves and restores every ``MissionState`` field as it is, whatever fields there are."""

import dataclasses
import json

import numpy as np
from test_supervisor_core import plan, status

from services.supervisor.config import SupervisorConfig
from services.supervisor.core import Supervisor
from services.supervisor.mission import MissionState
from services.supervisor.persistence import decode_state, encode_state
from services.supervisor.policy import State
from services.supervisor.snapshot import from_state, to_state, to_state_parts


def typed(value):
    """The value with the exact type of everything in it, comparable with ``==``."""
    if isinstance(value, np.ndarray):
        return np.ndarray, value.dtype.str, value.tolist()
    if hasattr(value, "to_state"):
        return type(value), value.to_state()
    if dataclasses.is_dataclass(value):
        return type(value), [typed(getattr(value, f.name)) for f in dataclasses.fields(value)]
    if isinstance(value, list | tuple):
        return type(value), [typed(v) for v in value]
    if isinstance(value, set):
        return type(value), sorted(typed(v) for v in value)
    return type(value), value


def mission_in_full():
    """Relocating after a visit, a look around, a completion and a failure: no field at its default."""
    config = SupervisorConfig(look_around_turns=1, look_around_after_s=1.0, completion_idle_s=5.0,
                              revisit_spacing=0.0)
    sup = Supervisor(config)
    sup.observe_odom(0.0, np.zeros(3), yaw=0.0)
    sup.observe_plan(plan([30, 0, 0], ids=[1]))
    for k in range(61):  # stamps as messages carry them: floats
        t = k / 2
        sup.observe_odom(t, np.array([t, 0.0, 0.0]), yaw=0.0)
        sup.observe_scan(t, np.array([[t, 0.5, -0.2], [t + 1.0, -0.5, -0.2]]), None)
    sup.observe_plan(plan())
    sup.observe_odom(31.5, np.array([30.0, 0, 0]), yaw=0.0)
    sup.observe_nav_status(status(sup.mission.active.goal_id, "reached", 32.0))
    sup.observe_odom(40.0, np.array([30.0, 0, 0]), yaw=0.0)
    assert sup.mission.state is State.COMPLETE
    sup.observe_plan(plan([28, 4, 0], ids=[2]))
    sup.observe_nav_status(status(sup.mission.active.goal_id, "failed", 41.0))
    sup.observe_plan(plan([-1, 3, 0], ids=[3]))
    goal = sup.mission.active.goal_id
    sup.observe_nav_status(status(goal, "active", 42.0, path_length=3.0, distance_remaining=2.5))
    sup.mission.looks = 1  # reset by the relocation goal; any value round-trips
    return sup.mission, config


def test_the_test_mission_sets_every_field():
    mission, config = mission_in_full()
    fresh = MissionState.start(config)
    assert mission.state is State.RELOCATING
    for f in dataclasses.fields(MissionState):
        assert typed(getattr(mission, f.name)) != typed(getattr(fresh, f.name)), f.name


def test_a_snapshot_round_trips_every_field_through_the_state_file():
    mission, _ = mission_in_full()
    text = encode_state(*to_state_parts(mission))
    back = from_state(decode_state(text))
    for f in dataclasses.fields(MissionState):
        assert typed(getattr(back, f.name)) == typed(getattr(mission, f.name)), f.name
    assert encode_state(*to_state_parts(back)) == text
    assert to_state(back) == to_state(mission)


def test_a_restored_mission_continues_like_the_original():
    mission, config = mission_in_full()
    twin = Supervisor(config, mission=from_state(json.loads(json.dumps(to_state(mission)))))
    sup = Supervisor(config, mission=mission)
    for s in (sup, twin):
        s.observe_nav_status(status(s.mission.active.goal_id, "reached", 43.0))
        s.observe_odom(44.0, np.array([27.0, 0.0, 0.0]), yaw=np.pi)
    assert sup.take() == twin.take() and to_state(twin.mission) == to_state(sup.mission)


def test_fields_missing_from_a_file_restore_to_their_defaults():
    mission, _ = mission_in_full()
    state = to_state(mission)
    for name in ("looked", "heading", "looks"):
        del state[name]
    back = from_state(state)
    assert back.looked == [] and back.heading is None and back.looks == 0
    assert back.goal_counter == mission.goal_counter
