"""``sge run``'s monitor trusts no message: one it cannot use is dropped, counted and logged once, and it
keeps recording; the bus's own decode drops are logged the 1st, 10th, 100th... time."""

import logging

import numpy as np

from app.mission.monitor import Monitor
from schemas import Header, MissionProgress, Pose, PoseStamped, RelocationGraph, TabooList, Vector3
from schemas.keys import POSE_GT, PROGRESS, RELOCATION_GRAPH, TABOO
from sge.bus import MemoryHub


def drops(monitor: Monitor, path: str) -> int:
    """Dropped on this topic, by the monitor or (should the schema reject it first) by its bus."""
    return sum(n for key, n in monitor.dropped.items() if key.endswith("." + path))


def taboo(n_centres: int, n_sizes: int) -> TabooList:
    # Built unchecked: the monitor must cope whether or not the schema would have refused it.
    return TabooList.model_construct(header=Header(), centres=np.ones((n_centres, 3)), half_sizes=np.ones(n_sizes),
                                     expires=np.ones(n_centres))


def test_a_taboo_list_whose_arrays_disagree_is_dropped_and_the_mission_goes_on(caplog):
    caplog.set_level(logging.WARNING)
    hub = MemoryHub("robot")
    monitor = Monitor(hub.bus())
    sim = hub.bus()
    for _ in range(5):
        sim.publish(TABOO, taboo(3, 2))
    sim.publish(TABOO, taboo(2, 2))
    sim.publish(PROGRESS, MissionProgress(state="exploring", waypoints=4))
    hub.drain()
    assert drops(monitor, "supervisor/taboo") == 5
    assert len(monitor.record.taboo_seen) == 1  # the good list's (equal) centres
    assert monitor.record.progress.waypoints == 4
    assert len([r for r in caplog.records if "dropped" in r.getMessage()]) == 1  # the 1st of five


def test_what_the_results_would_draw_is_never_recorded_broken():
    hub = MemoryHub("robot")
    monitor = Monitor(hub.bus())
    sim = hub.bus()
    nan = Vector3.model_construct(x=float("nan"), y=0.0, z=0.0)
    nan_pose = PoseStamped.model_construct(header=Header(stamp=1.0), pose=Pose.model_construct(position=nan))
    sim.publish(POSE_GT, nan_pose)
    hub.drain()  # a sensor stream: the next sample would overwrite it
    sim.publish(POSE_GT, PoseStamped(header=Header(stamp=2.0), pose=Pose(position=Vector3(x=1.0, y=2.0))))
    edge_to_nowhere = np.array([[0, 5]], np.int32)
    sim.publish(RELOCATION_GRAPH, RelocationGraph.model_construct(header=Header(), nodes=np.zeros((2, 3)),
                                                                   edges=edge_to_nowhere))
    hub.drain()
    assert monitor.record.trajectory == [(2.0, 1.0, 2.0, 0.0)]
    assert monitor.record.graph is None  # an edge to no node would fail the map
    assert drops(monitor, "sim/pose_gt") == 1 and drops(monitor, "supervisor/relocation_graph") == 1


def test_undecodable_messages_are_logged_the_first_tenth_and_hundredth_time(caplog):
    caplog.set_level(logging.WARNING, logger="sge.bus")
    hub = MemoryHub("robot")
    monitor = Monitor(hub.bus())
    for _ in range(150):
        hub.publish(PROGRESS.key("robot"), PROGRESS.stream, b"\x00garbage that is no message")
        hub.drain()
    assert monitor.dropped == {"dropped.decode.supervisor/progress": 150}
    lines = [r.getMessage() for r in caplog.records]
    assert len(lines) == 3 and [line.rsplit("#", 1)[1] for line in lines] == ["1]", "10]", "100]"]
