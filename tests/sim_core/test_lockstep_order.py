"""The sequencer keeps the in-memory hub's delivery FIFO: control messages one entry each, a sensor
subscription one waiting entry that takes its newest sample, a service's run of entries in one go."""

from sim_bridge.lockstep import Sequence


def record(replies: dict):
    """A dispatch that logs what each service is handed and answers from ``replies``."""
    log = []

    def dispatch(service, items):
        log.append((service, items))
        return [out for item in items for out in replies.get((service, item), [])]

    return log, dispatch


def test_control_messages_each_get_an_entry_and_subscribers_go_in_their_order():
    seq = Sequence({"plan": ["supervisor", "monitor"]}, sensor_paths=[])
    seq.published([("plan", 1), ("plan", 2)])
    log, dispatch = record({})
    seq.run(dispatch)
    assert log == [("supervisor", [("plan", 1)]), ("monitor", [("plan", 1)]),
                   ("supervisor", [("plan", 2)]), ("monitor", [("plan", 2)])]


def test_a_waiting_sensor_entry_takes_the_newest_sample():
    seq = Sequence({"lidar": ["odometry"]}, sensor_paths=["lidar"])
    seq.published([("lidar", 1), ("lidar", 2)])
    log, dispatch = record({})
    seq.run(dispatch)
    assert log == [("odometry", [("lidar", 2)])] and seq.overwritten == 1


def test_what_a_service_publishes_joins_the_end_and_a_run_goes_in_one_dispatch():
    seq = Sequence({"rgb": ["seg"], "depth": ["seg", "sampler"], "labels": ["sampler"]}, sensor_paths=["rgb", "depth"])
    seq.published([("rgb", 1), ("depth", 1)])
    log, dispatch = record({("seg", ("rgb", 1)): [("labels", 1)]})
    seq.run(dispatch)
    assert log == [("seg", [("rgb", 1), ("depth", 1)]), ("sampler", [("depth", 1), ("labels", 1)])]
    assert seq.delivered == 4


def test_a_service_that_is_down_stops_the_run_and_takes_the_same_entries_when_back():
    seq = Sequence({"plan": ["supervisor", "monitor"], "goal": ["sim"]}, sensor_paths=[])
    seq.published([("plan", 1), ("plan", 2)])
    log, answer = record({("supervisor", ("plan", 1)): [("goal", 7)]})
    down = True

    def dispatch(service, items):
        return None if down and service == "supervisor" else answer(service, items)

    seq.run(dispatch)
    assert seq.pending and log == []
    down = False
    seq.run(dispatch)
    assert not seq.pending
    assert log == [("supervisor", [("plan", 1)]), ("monitor", [("plan", 1)]), ("supervisor", [("plan", 2)]),
                   ("monitor", [("plan", 2)]), ("sim", [("goal", 7)])]


def test_a_restarted_service_is_first_handed_again_the_sensor_samples_it_took_without_publishing():
    seq = Sequence({"depth": ["sampler"], "labels": ["sampler"], "odom": ["sampler"], "plan": ["sampler"],
                    "candidates": ["planner"]}, sensor_paths=["depth", "labels", "odom"])
    seq.published([("odom", 1), ("depth", 1), ("plan", 1)])
    log, dispatch = record({("sampler", ("labels", 1)): [("candidates", 1)]})
    seq.run(dispatch)  # odom, depth and plan taken; nothing published: all held in the sampler's memory
    seq.published([("labels", 1)])
    assert seq.restarted("sampler") == 2  # killed before the labels: its odometry and depth image are lost
    seq.run(dispatch)
    assert log[1:] == [("sampler", [("odom", 1), ("depth", 1), ("labels", 1)]), ("planner", [("candidates", 1)])]
    assert seq.restarted("sampler") == 0  # it published since: nothing it took is held only in memory


def test_a_restarted_service_is_not_handed_an_old_sample_where_a_newer_one_waits():
    seq = Sequence({"depth": ["sampler"]}, sensor_paths=["depth"])
    seq.published([("depth", 1)])
    log, dispatch = record({})
    seq.run(dispatch)
    seq.published([("depth", 2)])
    assert seq.restarted("sampler") == 0
    seq.run(dispatch)
    assert log == [("sampler", [("depth", 1)]), ("sampler", [("depth", 2)])]
