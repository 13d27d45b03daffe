"""The exploration benchmark's bookkeeping: volume at equal times, the Markdown tables, the plot."""

from pathlib import Path

from app.mission.config import MissionConfig
from app.mission.monitor import MissionRecord
from app.mission.report import volume_at
from bench.exploration import _job_key, _key, jobs_for, plot_tables, tables_markdown


def row(world, planner, seed, volume, at600, budget=1500.0):
    return {"world": world, "planner": planner, "seed": seed, "budget_s": budget, "explored_volume": volume,
            "coverage": volume / 100,
            "distance": 10.0 * seed, "time": 600.0, "stuck_events": seed, "complete": seed == 0,
            "class_share": {"trail": 0.5}, "volume_at": {"600": at600}}


def test_volume_at_takes_the_last_sample_at_or_before_each_time_and_keeps_the_final_one():
    record = MissionRecord(metrics_series=[(0.0, 0.0, 0.0), (299.5, 10.0, 1.0), (300.0, 12.0, 1.0), (700.0, 30.0, 2.0)])
    assert volume_at(record, [100, 300, 600, 1800]) == {"100": 0.0, "300": 12.0, "600": 12.0, "1800": 30.0}
    assert volume_at(MissionRecord(), [300]) == {}


def test_tables_name_every_group_with_mean_std_and_n(tmp_path: Path):
    rows = [row("campus", "sge", 0, 1000.0, 500.0), row("campus", "sge", 1, 1200.0, 700.0),
            row("campus", "sge", 0, 2000.0, 500.0, budget=3600.0),
            row("campus", "sge+no_taboo", 0, 900.0, 400.0), row("forest_trail", "sge+trail_interest", 0, 800.0, 300.0),
            row("forest_trail", "nbv", 0, 600.0, 300.0)]
    md = tables_markdown(rows, "sge bench exploration --seeds 2")
    assert "| campus | sge | oracle | 1500 | memory | 2 | 1100 ± 100 | 600 ± 100 | 11.0 ± 1.0 |" in md  # a row per budget
    assert "| campus | sge | oracle | 3600 | memory | 1 | 2000 ± 0 |" in md
    assert "| sge+no_taboo | 1 | 900 ± 0 | 400 ± 0 |" in md
    assert "| sge+trail_interest | oracle | 1 | 800 ± 0 | 0 ± 0 | 50.0 ± 0.0 |" in md
    assert "| nbv | oracle | 1 | 600 ± 0 |" in md  # the next-best-view baseline in Table III too
    zenoh = tables_markdown(rows + [{**row("campus", "sge", 0, 1300.0, 650.0), "transport": "zenoh"}], "")
    assert "| campus | sge | oracle | 1500 | zenoh | 1 | 1300 ± 0 | 650 ± 0 |" in zenoh  # a row per transport
    assert "| campus | sge | oracle | 1500 | memory | 2 | 1100 ± 100 |" in zenoh
    model = tables_markdown(rows + [{**row("forest_trail", "sge+trail_interest", 0, 700.0, 300.0), "segmentation": "model"}], "")
    assert "| sge+trail_interest | model | 1 | 700 ± 0 |" in model  # a row per labels
    assert "| sge+trail_interest | oracle | 1 | 800 ± 0 |" in model
    plot_tables(tmp_path / "tables.png", rows)
    assert (tmp_path / "tables.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_table_one_gives_volume_per_metre_turning_and_the_time_and_distance_to_each_coverage_mark():
    reached = {"50": {"time": 100.0, "distance": 80.0}, "90": {"time": 400.0, "distance": 300.0}, "95": None}
    rows = [{**row("mine", "sge", 0, 1000.0, 500.0), "volume_per_distance": 6.0, "turning": 40.0, "goals_behind": 3,
             "to_coverage": reached},
            {**row("mine", "sge", 1, 1200.0, 700.0), "volume_per_distance": 8.0, "turning": 60.0, "goals_behind": 5,
             "to_coverage": {**reached, "50": {"time": 200.0, "distance": 120.0}, "90": None}}]
    md = tables_markdown(rows, "")
    assert "| 7.0 ± 1.0 | 50 ± 10 | 4 ± 1 | 150 / 400 (1/2) / — | 100 / 300 (1/2) / — |" in md
    assert "| nan ± nan | nan ± nan | nan ± nan | — / — / — |" in tables_markdown([row("mine", "sge", 0, 1.0, 1.0)], "")  # older rows


def test_a_job_and_the_result_of_its_mission_share_one_key(tmp_path: Path):
    jobs = jobs_for(["I", "II"], ["campus"], 1, 1500.0, tmp_path)
    for job in jobs:
        mission = MissionConfig(**job)
        result = {"world": mission.world, "planner": mission.label, "seed": mission.seed, "budget_s": job["budget_s"]}
        assert _job_key(job) == _key(result)
    assert len({_job_key(j) for j in jobs}) == len(jobs) == 4 + 5  # four planners, five ablations
    over_zenoh = jobs_for(["I"], ["campus"], 1, 1500.0, tmp_path, transport="zenoh")
    assert {_job_key(j)[-2] for j in over_zenoh} == {"zenoh"} and not {_job_key(j) for j in over_zenoh} & {_job_key(j) for j in jobs}
    assert all(j["results_dir"].endswith("-zenoh") for j in over_zenoh)
    with_model = jobs_for(["I"], ["campus"], 1, 1500.0, tmp_path, segmentation="model")
    assert not {_job_key(j) for j in with_model} & {_job_key(j) for j in jobs}
    assert all(j["results_dir"].endswith("-model") for j in with_model)
