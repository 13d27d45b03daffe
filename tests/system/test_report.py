"""The results folder's map shows what the numbers count: the simulator's voxels, the taboo regions there were."""

import logging

import numpy as np

from app.mission.config import MissionConfig
from app.mission.monitor import MissionRecord
from app.mission.report import explored_raster, map_title, plot_map, simulator_explored, to_coverage
from schemas import SimMetrics
from sim_bridge.metrics import EXPLORED_FILE


def test_the_title_names_taboo_regions_only_when_there_were_some():
    mission = MissionConfig(world="box")
    record = MissionRecord(metrics=SimMetrics(coverage=95.04))
    assert map_title(record, mission) == "sge on box: 95.0 % explored, no taboo regions"
    record.taboo_seen[(1, 2)] = np.array([1.0, 2.0, 0.0, 2.0])
    assert map_title(record, mission).endswith("1 taboo region (red)")


def test_the_explored_raster_puts_each_column_where_its_voxels_are():
    columns = np.array([[-20, -20], [19, 19], [0, 5]])
    grid, (x0, x1, y0, y1) = explored_raster(columns, np.array([3, 1, 2]), 0.5)
    assert (x0, x1, y0, y1) == (-10.0, 10.0, -10.0, 10.0)
    assert grid.shape == (40, 40) and grid.sum() == 6 and grid[20, 25] == 2


def test_a_missing_or_corrupt_explored_file_leaves_the_map_without_it(tmp_path, caplog):
    assert simulator_explored(tmp_path) is None
    (tmp_path / EXPLORED_FILE).write_bytes(b"PK\x03\x04 not a zip")
    with caplog.at_level(logging.WARNING, "sge.mission"):
        assert simulator_explored(tmp_path) is None
    assert "does not read" in caplog.text
    record = MissionRecord(trajectory=[(0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 0.0, 0.0)])
    plot_map(tmp_path / "map.png", record, MissionConfig(world="box"), explored=None)
    assert (tmp_path / "map.png").stat().st_size > 0


def test_time_and_distance_to_coverage_are_where_the_volume_first_reaches_each_mark():
    record = MissionRecord(metrics=SimMetrics(explorable_volume=100.0),
                           metrics_series=[(10.0, 20.0, 5.0), (20.0, 55.0, 12.0), (30.0, 91.0, 30.0), (40.0, 94.0, 41.0)])
    marks = to_coverage(record, (50, 90, 95))
    assert marks == {"50": {"time": 20.0, "distance": 12.0}, "90": {"time": 30.0, "distance": 30.0}, "95": None}
    assert to_coverage(MissionRecord(), (50,)) == {"50": None}  # no explorable volume, no series
