import numpy as np
import pytest
from pydantic import ValidationError
from validator_scenes import flat, with_box

from schemas import ExploredUpdate, Header, PointCloud, TabooList, WaypointCandidates
from services.validator.boundary import Boundary
from services.validator.config import BoundarySettings, ValidatorConfig
from services.validator.core import MalformedCandidates, MalformedTaboo, NoRobotPose, Validator


def test_unbounded_accepts_everything():
    points = np.array([[1e6, -1e6, 50.0], [0.0, 0.0, 0.0]])
    assert Boundary(BoundarySettings()).inside(points).tolist() == [True, True]


def test_boundary_box():
    b = Boundary(BoundarySettings(box=(-10, -5, -1, 10, 5, 3)))
    points = np.array([[0, 0, 0], [9.9, 4.9, 2.9], [10.1, 0, 0], [0, -5.1, 0], [0, 0, 3.5], [0, 0, -2]])
    assert b.inside(points.astype(float)).tolist() == [True, True, False, False, False, False]


def test_boundary_polygon_is_xy_only():
    l_shape = [(0, 0), (10, 0), (10, 4), (4, 4), (4, 10), (0, 10)]
    b = Boundary(BoundarySettings(polygon=l_shape))
    points = np.array([[2, 2, 0], [8, 2, 100], [2, 8, -5], [8, 8, 0], [-1, 2, 0]], dtype=float)
    assert b.inside(points).tolist() == [True, True, True, False, False]


def test_boundary_box_and_polygon_both_apply():
    b = Boundary(BoundarySettings(box=(0, 0, -1, 10, 10, 1), polygon=[(0, 0), (10, 0), (0, 10)]))
    assert b.inside(np.array([[1.0, 1.0, 0.0], [9.0, 9.0, 0.0], [1.0, 1.0, 2.0]])).tolist() == [True, False, False]


def test_boundary_settings_are_validated():
    with pytest.raises(ValidationError):
        BoundarySettings(box=(0, 0, 0, -1, 1, 1))
    with pytest.raises(ValidationError):
        BoundarySettings(polygon=[(0, 0), (1, 1)])


def taboo(centres, half_sizes, expires):
    return TabooList(centres=np.array(centres, float), half_sizes=np.array(half_sizes, float), expires=np.array(expires, float))


def test_taboo_radius_and_explored_z_tolerance_come_from_the_config():
    v = Validator(ValidatorConfig(traversability={"enabled": False}, taboo_radius=1.0, explored_z_tolerance=0.3))
    v.set_taboo(taboo([[0, 0, 0]], [2.0], [100.0]))
    v.add_explored(ExploredUpdate(voxel_size=1.0, voxels=np.array([[10, 0, -1]], dtype=np.int32)))
    points = [[2.9, 0.0, 0.0], [10.5, 0.5, 0.2], [1.0, 8.0, 0.0]]
    assert v.validate(candidates(points, stamp=5.0))[1].reasons.tolist() == ["taboo", "explored", ""]
    v.reconfigure(ValidatorConfig(traversability={"enabled": False}, taboo_radius=0.0, explored_z_tolerance=0.0))
    assert v.validate(candidates(points, stamp=5.0))[1].reasons.tolist() == ["", "", ""]
    assert v.validate(candidates([[2.0, 0.0, 0.0]], stamp=100.0))[1].reasons.tolist() == [""]  # expired


def test_taboo_list_with_inconsistent_lengths_keeps_the_previous_one():
    v = Validator(ValidatorConfig(traversability={"enabled": False}))
    v.set_taboo(taboo([[0, 0, 0]], [2.0], [100.0]))
    with pytest.raises(MalformedTaboo, match="lengths differ"):
        v.set_taboo(taboo([[5, 5, 0]], [1.0, 2.0], [5.0]))
    assert v.validate(candidates([[0.0, 0.0, 0.0]]))[1].reasons.tolist() == ["taboo"]


def candidates(points, stamp=12.5):
    pts = np.asarray(points, dtype=float)
    return WaypointCandidates(
        header=Header(stamp=stamp, seq=7),
        points=pts,
        utility=np.arange(len(pts), dtype=np.float32),
        pixels=np.zeros((len(pts), 2), dtype=np.int32),
    )


def scan(points, stamp=12.0):
    return PointCloud(header=Header(stamp=stamp), xyz=np.asarray(points, dtype=np.float32))


def test_checks_run_in_order_and_each_reason_is_counted():
    v = Validator(ValidatorConfig(boundary={"box": (-20, -20, -5, 20, 20, 5)}))
    v.set_robot(np.zeros(3))
    v.add_scan(scan(with_box(flat(extent=8.0), 4.0, 0.0, 1.5, 0.5)))
    v.set_taboo(taboo([[0, 5, 0]], [2.0], [100.0]))
    v.add_explored(ExploredUpdate(voxel_size=1.0, voxels=np.array([[-3, 0, 0]], dtype=np.int32), full=True))
    points = [
        [1.0, -2.0, 0.0],  # valid
        [30.0, 5.0, 0.0],  # outside the box (and in no other region)
        [4.0, 0.0, 0.5],  # on the box
        [0.0, 5.0, 0.0],  # in the taboo cube
        [-2.5, 0.5, 0.0],  # explored
        [0.0, 0.0, 0.0],  # made NaN below: the codec refuses it, the validator called in-process still holds
        [30.0, 5.0, 0.5],  # outside the box and would also fail later checks: boundary wins
    ]
    msg = candidates(points)
    msg.points[5, 0] = np.nan
    out, verdict = v.validate(msg)
    assert verdict.reasons.tolist() == ["", "boundary", "obstacle", "taboo", "explored", "invalid", "boundary"]
    assert out.rejected == {"boundary": 2, "obstacle": 1, "taboo": 1, "explored": 1, "invalid": 1}
    assert out.points.tolist() == [[1.0, -2.0, 0.0]]
    assert out.utility.tolist() == [0.0]
    assert (out.header.stamp, out.header.seq) == (12.5, 7)


def test_traversability_can_be_switched_off():
    v = Validator(ValidatorConfig(traversability={"enabled": False}))
    v.set_robot(np.zeros(3))
    v.add_scan(scan(with_box(flat(extent=8.0), 4.0, 0.0, 1.5, 0.5)))
    _, verdict = v.validate(candidates([[4.0, 0.0, 0.5]]))
    assert verdict.reasons.tolist() == [""]


def test_malformed_candidates_and_scans_without_pose_are_typed_failures():
    v = Validator(ValidatorConfig())
    with pytest.raises(NoRobotPose):
        v.add_scan(scan(flat(extent=2.0)))
    bad = candidates([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]).model_copy(update={"utility": np.zeros(1, np.float32)})
    with pytest.raises(MalformedCandidates):
        v.validate(bad)


def test_reconfigure_keeps_the_height_grid_unless_its_geometry_changes():
    v = Validator(ValidatorConfig())
    v.set_robot(np.zeros(3))
    v.add_scan(scan(with_box(flat(extent=8.0), 4.0, 0.0, 1.5, 0.5)))
    grid = v.traversability
    v.reconfigure(ValidatorConfig(taboo_radius=2.0, boundary={"box": (-1, -1, -1, 1, 1, 1)}))
    assert v.traversability is grid
    assert v.validate(candidates([[4.0, 0.0, 0.5]]))[1].reasons.tolist() == ["boundary"]
    v.reconfigure(ValidatorConfig(traversability={"cell_size": 0.5}))
    assert v.traversability is not grid
