"""The ground's planes that hold the odometry's height."""

from __future__ import annotations

import numpy as np
import pytest

from services.odometry.ground import GroundPlanes


def slope(x, y):
    return 0.12 * x - 0.05 * y + 3.0


def rings(x0: float, y0: float, radii=(3.0, 3.6, 4.4, 5.5, 7.0), lift: float = 0.0, tilt=(0.0, 0.0),
          arc=(0.0, 2 * np.pi)):
    """A spinning LiDAR's ground rings around (x0, y0) on the slope, lifted by ``lift`` and tilted by
    ``tilt`` (height per metre along x and y from the centre)."""
    angles = np.linspace(*arc, 900, endpoint=False)
    points = [np.column_stack([x0 + r * np.cos(angles), y0 + r * np.sin(angles)]) for r in radii]
    xy = np.vstack(points)
    error = lift + tilt[0] * (xy[:, 0] - x0) + tilt[1] * (xy[:, 1] - y0)
    return np.column_stack([xy, slope(xy[:, 0], xy[:, 1]) + error])


def offset(planes: GroundPlanes, points: np.ndarray, centre=(2.1, 0.5)):
    return planes.offset(points, np.array([*centre, 0.0]))


def seen_along_a_drive(planes: GroundPlanes) -> None:
    for x in np.arange(0.0, 4.0, 0.2):
        planes.add(rings(x, 0.3 * x))


def test_the_height_above_the_planes_seen_before_is_found_on_a_slope():
    planes = GroundPlanes(1.0)
    seen_along_a_drive(planes)
    assert offset(planes, rings(2.1, 0.5, lift=0.08)) == pytest.approx([0.08, 0, 0], abs=0.005)
    assert offset(planes, rings(2.1, 0.5, lift=-0.05, tilt=(0.01, -0.004))) == pytest.approx(
        [-0.05, 0.01, -0.004], abs=0.001)
    # points off their cells' centres, all the same way (a cell's mean height would be 2 cm off)
    xy = np.stack(np.meshgrid(np.arange(-2, 6) + 0.85, np.arange(-2, 4) + 0.85), -1).reshape(-1, 2)
    corners = np.column_stack([xy, slope(xy[:, 0], xy[:, 1]) + 0.03]).repeat(3, axis=0)
    assert offset(planes, corners)[0] == pytest.approx(0.03, abs=0.005)


def test_nothing_is_said_before_the_ground_is_seen_or_where_it_never_was():
    planes = GroundPlanes(1.0)
    assert offset(planes, rings(0.0, 0.0)) is None
    seen_along_a_drive(planes)
    assert offset(planes, rings(200.0, 200.0), centre=(200.0, 200.0)) is None


def test_a_single_ring_arc_through_a_cell_fixes_no_plane():
    planes = GroundPlanes(1.0)
    planes.add(rings(0.0, 0.0, radii=(4.0,)))
    assert offset(planes, rings(0.0, 0.0, radii=(4.0,), lift=0.1)) is None


def test_a_trunk_and_a_surface_above_are_not_taken_for_the_ground():
    planes = GroundPlanes(1.0)
    seen_along_a_drive(planes)
    trunk = np.column_stack([np.full(400, 2.5), np.full(400, 4.2), slope(2.5, 4.2) + np.linspace(0, 2, 400)])
    planes.add(trunk)  # its cell no longer fits a plane
    above = rings(2.0, 0.6, lift=1.0, arc=(0.0, 1.0))[::6]  # a ramp over part of the view
    found = offset(planes, np.vstack([rings(2.0, 0.6, lift=0.05), trunk, above]), centre=(2.0, 0.6))
    assert found == pytest.approx([0.05, 0, 0], abs=0.005)
