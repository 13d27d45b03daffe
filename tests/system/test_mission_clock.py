"""sge run's view of the simulator's pace: the achieved real-time factor and when to give up."""

from app.mission.cli import WallLimit
from app.mission.live import AchievedRate


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_achieved_rate_is_sim_seconds_per_wall_second_over_the_window():
    clock = Clock()
    rate = AchievedRate(window_s=10.0, clock=clock)
    assert rate.update(0.0) == 0.0
    for second in range(1, 31):
        clock.t = float(second)
        achieved = rate.update(4.0 * second if second <= 15 else 60.0 + 1.0 * (second - 15))
    assert achieved == 1.0  # the last ten wall seconds, not the whole run


def test_lockstepped_missions_end_only_when_sim_time_stops_moving():
    clock = Clock()
    wall = WallLimit(100.0, per_step=True, clock=clock)
    for second in range(0, 1000, 10):  # slow but moving: never given up
        clock.t = float(second)
        assert not wall.reached(second / 10)
    clock.t += 101.0
    assert wall.reached(99.0) and "no sim-time progress" in wall.reason  # the same sim time as 101 s ago


def test_free_running_missions_have_a_bound_on_the_whole_run():
    clock = Clock()
    wall = WallLimit(100.0, per_step=False, clock=clock)
    clock.t = 99.0
    assert not wall.reached(50.0)
    clock.t = 101.0
    assert wall.reached(60.0) and "wall-clock limit" in wall.reason
