"""The sequencer keeps the in-memory hub's delivery FIFO: control messages one entry each, a sensor
subscription one waiting entry that takes its newest sample, a service's run of entries in one go."""

from schemas import Sequenced
from schemas.codec import decode, encode
from sim_bridge.lockstep import Sequence


def record(replies: dict, groups: list | None = None):
    """A dispatch that logs what each service is handed (and, into ``groups``, how it was grouped) and
    answers from ``replies``, after each group what its items publish."""
    log = []

    def dispatch(service, handed):
        log.append((service, [item for group in handed for item in group]))
        if groups is not None:
            groups.append((service, handed))
        return [[out for item in group for out in replies.get((service, item), [])] for group in handed]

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

    def dispatch(service, groups):
        return None if down and service == "supervisor" else answer(service, groups)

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


def per_service(log) -> dict:
    """What each service was handed, in order."""
    handed = {}
    for service, items in log:
        handed.setdefault(service, []).extend(items)
    return handed


def _step_mission(ahead: bool):
    """A simulator step's samples and a pipeline behind them: seg makes labels, the sampler candidates, the
    planner a plan; everyone takes the clock (published last), odometry an odom sample the sampler takes."""
    subscribers = {"pose": ["odometry"], "depth": ["sampler"], "labels_gt": ["seg"], "clock": ["seg", "sampler", "odometry", "planner"],
                   "odom": ["sampler", "planner"], "labels": ["sampler"], "candidates": ["planner"], "plan": ["sampler"]}
    seq = Sequence(subscribers, sensor_paths=["pose", "depth", "labels_gt", "clock", "odom", "labels"],
                   publishers={"pose": [], "depth": [], "labels_gt": [], "clock": [], "odom": ["odometry"],
                               "labels": ["seg"]} if ahead else None)
    replies = {("seg", ("labels_gt", 1)): [("labels", 1)], ("odometry", ("pose", 1)): [("odom", 1)],
               ("sampler", ("labels", 1)): [("candidates", 1)], ("planner", ("candidates", 1)): [("plan", 1)]}
    seq.published([("pose", 1), ("depth", 1), ("labels_gt", 1), ("clock", 1)])
    return seq, replies


def test_entries_handed_ahead_keep_the_order_of_every_service_and_of_what_they_publish():
    """Each service gets the same messages in the same order, and the FIFO the same publications in the
    same places, as without handing ahead, in fewer dispatches."""
    handed, counts = {}, {}
    for ahead in (False, True):
        seq, replies = _step_mission(ahead)
        log, dispatch = record(replies)
        seq.run(dispatch)
        handed[ahead] = per_service(log)
        counts[ahead] = len(log), seq.delivered
    assert handed[True] == handed[False]
    assert handed[True]["sampler"] == [("depth", 1), ("clock", 1), ("odom", 1), ("labels", 1), ("plan", 1)]
    assert counts[True][1] == counts[False][1] and counts[True][0] < counts[False][0]


def test_a_sample_that_a_service_in_front_may_still_replace_waits_its_turn():
    def run(publishers):
        seq = Sequence({"clock": ["sampler", "odometry"], "odom": ["sampler"], "pose": ["odometry"]},
                       sensor_paths=["clock", "odom", "pose"], publishers=publishers)
        seq.published([("clock", 1), ("odom", 1), ("pose", 2)])
        groups = []
        log, dispatch = record({("odometry", ("pose", 2)): [("odom", 2)]}, groups)
        seq.run(dispatch)
        return log, groups

    log, groups = run({"clock": [], "pose": [], "odom": ["odometry"]})
    # odometry, in front, publishes odometry samples: the sampler's waits; odometry's pose goes with its clock
    assert groups[:2] == [("sampler", [[("clock", 1)]]), ("odometry", [[("clock", 1)], [("pose", 2)]])]
    assert [i for name, items in log if name == "sampler" for i in items] == [("clock", 1), ("odom", 1), ("odom", 2)]
    assert per_service(log) == per_service(run(None)[0])


def test_a_service_down_with_entries_handed_ahead_takes_them_all_again_when_back():
    seq, replies = _step_mission(ahead=True)
    log, answer = record(replies)
    down = True

    def dispatch(service, groups):
        return None if down and service == "sampler" else answer(service, groups)

    seq.run(dispatch)
    assert seq.pending
    down = False
    seq.run(dispatch)
    assert not seq.pending
    assert [i for name, items in log if name == "sampler" for i in items] == [
        ("depth", 1), ("clock", 1), ("odom", 1), ("labels", 1), ("plan", 1)]


def test_a_grouped_delivery_splits_into_its_groups_on_the_far_side_and_groups_that_do_not_fit_are_none():
    groups = [[("labels", 1)], [("clock", 2), ("odom", 3)]]
    assert decode(encode(Sequenced.grouped(groups)), Sequenced).split() == groups
    assert Sequenced(items=[("labels", 1)]).split() == [[("labels", 1)]]  # a simulator that does not group
    assert Sequenced.grouped([[("labels", 1)], []]).split() == [[("labels", 1)], []]  # an answer: nothing published
    assert Sequenced(items=[("labels", 1)], groups=[2]).split() is None


def test_a_sample_from_a_service_not_listed_as_its_publisher_is_counted_and_then_waited_for():
    seq = Sequence({"clock": ["seg"], "labels": ["sampler"]}, sensor_paths=["clock", "labels"],
                   publishers={"clock": [], "labels": []})
    seq.published([("clock", 1)])
    log, dispatch = record({("seg", ("clock", 1)): [("labels", 1)]})
    seq.run(dispatch)
    assert seq.undeclared == 1 and seq.publishers["labels"] == {"seg"}
