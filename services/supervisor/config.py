from pathlib import Path

from pydantic import Field

from sge.settings import ServiceSettings, service_config


class SupervisorConfig(ServiceSettings):
    model_config = service_config("supervisor")

    # Goals and their time budget (message time).
    reach_tolerance: float = Field(1.0, gt=0)  # m, tau: a goal this close counts as reached
    nominal_speed: float = Field(1.0, gt=0)  # m/s, turns path length into an estimated traverse time
    min_traverse_s: float = Field(8.0, ge=0)  # s, floor of the estimate (turning, accelerating)
    expiry_factor: float = Field(1.5, gt=0)  # a goal expires past this times its estimate (paper: 150 %)

    # Taboo regions: a cube of ``taboo_volume`` around a failed goal for c * (t_planned - t'_planned)^2.
    taboo_enabled: bool = True
    taboo_volume: float = Field(64.0, gt=0)  # m^3 (a 4 m cube)
    taboo_c: float = Field(1.0, ge=0)  # 1/s
    # A goal that failed without progress gives t_planned == t'_planned, i.e. zero duration: it still
    # stands for this long so that the validator sees it and the same waypoint is not resent at once.
    taboo_min_duration_s: float = Field(30.0, ge=0)
    taboo_max_duration_s: float | None = Field(None, gt=0)  # optional cap; None = the paper's formula
    # The cube narrows to the free space around its goal (a doorway's width, not the rooms beside it),
    # down to a cube of this side.
    taboo_min_side: float = Field(1.0, gt=0)  # m
    # Before completion, regions that may shut off the rest of the site are lifted (each place once)
    # and the robot looks around again; false: complete with them standing.
    taboo_lift_before_complete: bool = True

    # Explored region: voxels holding registered-scan points near the robot, and up to the open-space
    # radius where a strip this wide runs free of obstacles to them (a doorway narrower than it keeps
    # the room behind unexplored). Off by default (open radius = radius): 6 m helped the fast-profile
    # sweeps but starved make run's goal list (BENCHMARKS.md).
    explored_radius: float = Field(3.0, gt=0)  # m
    explored_open_radius: float = Field(3.0, gt=0)  # m
    explored_strip_width: float = Field(1.5, gt=0)  # m
    voxel_size: float = Field(1.0, gt=0)  # m
    explored_full_period_s: float = Field(5.0, gt=0)  # s, whole set republished for late joiners

    # Relocation graph and manoeuvre.
    relocation_enabled: bool = True
    relocation_distance: float = Field(20.0, gt=0)  # m, goals farther than this are reached via the graph
    node_spacing: float = Field(2.0, gt=0)  # m, d_thresh
    connect_radius: float = Field(3.5, gt=0)  # m, d_connect

    # Mission.
    # With no valid waypoint, turn in place (the camera only sees ahead) before declaring completion.
    look_around_turns: int = Field(3, ge=0)  # turns of 360 / (turns + 1) degrees; 0 = never look around
    look_around_after_s: float = Field(2.0, ge=0)  # s with no pending waypoint before each turn
    # Then drive the graph to the nearest traversed place farther than this from every place looked
    # around from, and look around there; 0 = never revisit. 3 m: looking sideways from a corridor shows
    # a room through a door only within about the corridor's width along it (indoor seed 1: 6 m left
    # rooms unseen, 90 % coverage; 3 m: 106 %).
    revisit_spacing: float = Field(3.0, ge=0)  # m
    completion_idle_s: float = Field(20.0, ge=0)  # s with no valid waypoint and nothing to revisit, to complete
    progress_period_s: float = Field(1.0, gt=0)  # s of message time

    # Restart safety: state is written here (atomically) and loaded at start; None = not persisted.
    state_dir: Path | None = None
    persist_period_s: float = Field(1.0, ge=0)  # s of message time between writes of slow-changing state
    plan_request_timeout_s: float = Field(1.0, gt=0)  # wall s a resumed mission waits for the planner's plan
