"""Planner variants and ablations as per-service configuration: baselines swap in by config alone."""

from __future__ import annotations

from pathlib import Path

from app.access import PUBLISHERS
from app.mission.config import MissionConfig
from app.services import SERVICES, ServiceSpec, mission_services
from schemas.keys import Stream
from sge.settings import deep_merge

# What each planner changes on top of the services' defaults (which services run: app.services).
PLANNERS: dict[str, dict[str, dict]] = {
    "sge": {},
    "sge_uniform": {"sampler": {"mode": "uniform"}},
    "frontier": {"sim_bridge": {"camera_enabled": False}},  # LiDAR alone: skip rendering frames
    "nbv": {"sim_bridge": {"camera_enabled": False}, "frontier": {"strategy": "next_best_view"}},
}

ABLATIONS: dict[str, dict[str, dict]] = {
    "no_taboo": {"supervisor": {"taboo_enabled": False}},
    "no_relocation": {"supervisor": {"relocation_enabled": False}},
    "no_ca": {"sampler": {"c_a": 0.0}},
    "no_cb": {"sampler": {"c_b_scale": 0.0}},
    "no_cd": {"sampler": {"c_d": 0.0}},
    # The trail is the object of interest, with slightly higher c_a and c_c (paper, Table III); grass and
    # vegetation lose their baseline, since in a forest they fill most of the image and their summed
    # baseline mass outweighs the trail's few pixels.
    "trail_interest": {"sampler": {"roles": {"trail": {"role": "traversable", "interest": True, "c_a": 4.0}},
                                   "c_c": 0.3, "baseline_value": 0.0}},
}


# Sensor and solver settings per profile. "fast" is what benchmark sweeps run: a 160 x 120 camera and
# 450 LiDAR columns (a quarter and a half of the rays), so that many missions fit in an hour on two
# cores. On the in-memory bus the solver budget is deterministic (app.mission.memory).
PROFILES: dict[str, dict[str, dict]] = {
    "full": {},
    "fast": {"sim_bridge": {"camera": {"width": 160, "height": 120}, "lidar": {"columns": 450}}},
    "vlp16": {"sim_bridge": {"lidar": {"columns": 1800, "rate_hz": 10.0}}},  # a real VLP-16's 1800 columns at 10 Hz
}


# KISS-ICP deskews a sweep with one twist; the simulated base changes its twist every 0.1 s physics step,
# so its sweeps are one step long (10 Hz, a VLP-16's default rate): BENCHMARKS.md, "Odometry".
KISS_SENSORS = {"sim_bridge": {"lidar": {"rate_hz": 10.0, "motion_distortion": True}}}


def service_overrides(mission: MissionConfig) -> dict[str, dict]:
    """Config values per service for this mission, on top of each service's defaults or YAML file."""
    out: dict[str, dict] = {
        "sim_bridge": {"world": mission.world, "seed": mission.seed, "real_time_factor": mission.real_time_factor,
                       "max_sim_time": mission.budget_s, "odometry_frame": mission.odometry != "ground_truth"},
        "sampler": {"seed": mission.seed},
        "segmentation": {"mode": mission.segmentation},
        "odometry": {"source": mission.odometry},
    }
    if mission.stepped:
        out = deep_merge(out, lockstep_values(mission))
    out = deep_merge(out, PROFILES[mission.profile])
    if mission.odometry == "kiss_icp":
        out = deep_merge(out, KISS_SENSORS)
    out = deep_merge(out, PLANNERS[mission.planner])
    for name in mission.ablations:
        out = deep_merge(out, ABLATIONS[name])
    out = deep_merge(out, mission.overrides)
    running = mission_services(mission.planner)
    return {name: values for name, values in out.items() if name in running}


def lockstep_values(mission: MissionConfig) -> dict[str, dict]:
    """The simulator keeps step with every other service of the mission; in the exact order, every
    service (the simulator too) handles messages only when the simulator says."""
    names = mission_services(mission.planner)
    clock = next(name for name in names if SERVICES[name].drives_clock)
    out = {clock: {"lockstep": {"services": [name for name in names if name != clock], "order": mission.lockstep}}}
    if mission.lockstep == "exact":
        out = deep_merge(out, {name: {"sequenced": True} for name in names})
        publishers = {t.path: [n for n in who if n in names] for t, who in PUBLISHERS.items() if t.stream is Stream.SENSOR}
        out[clock]["lockstep"]["publishers"] = publishers
    return out


def run_values(mission: MissionConfig, spec: ServiceSpec, state_root: Path | None, stepped: bool) -> dict:
    """This mission's values for one service plus the run's own: robot name and folders
    (``state_root`` None: a service that keeps state keeps none on disk), and with ``stepped`` (the
    simulator steps the mission: in memory, or lock-stepped) the service's values for that."""
    values = deep_merge(service_overrides(mission).get(spec.name, {}), {"robot": mission.robot})
    if stepped:
        values.update(spec.stepped)
    if spec.keeps_state:
        values["state_dir"] = None if state_root is None else str(state_root / spec.name)
    if spec.writes_results:
        values["results_dir"] = str(mission.sim_results_dir)
    return values
