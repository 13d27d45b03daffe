"""The box world against analytic answers: ranges to walls, hit classes, mud, camera pixels."""

import numpy as np
import pytest

from schemas.classes import CLASS_ID
from sim_bridge.view import pinhole_frames
from sim_bridge.worlds import make_world


def cast(world, origin, direction):
    ranges, classes, _ = world.raycast(np.array([origin], float), np.array([direction], float))
    return float(ranges[0]), int(classes[0])


def test_ranges_to_outer_walls():
    world = make_world("box")
    assert cast(world, (-5, -5, 0.5), (1, 0, 0)) == pytest.approx((15.0, CLASS_ID["wall"]), abs=1e-4)
    assert cast(world, (-5, -5, 0.5), (-1, 0, 0)) == pytest.approx((5.0, CLASS_ID["wall"]), abs=1e-4)
    assert cast(world, (-5, -5, 0.5), (0, 1, 0)) == pytest.approx((15.0, CLASS_ID["wall"]), abs=1e-4)
    r, c = cast(world, (0, 0, 1.0), (1, 1, 0))
    assert r == pytest.approx(10 * np.sqrt(2), abs=1e-4) and c == CLASS_ID["wall"]
    assert cast(world, (3, 2, 1.0), (0, 0, -1)) == pytest.approx((1.0, CLASS_ID["ground"]), abs=1e-5)


def test_rays_above_the_walls_escape_and_size_parameter_moves_them():
    world = make_world("box", size=30.0, wall_height=1.0)
    assert cast(world, (0, 0, 0.5), (1, 0, 0))[0] == pytest.approx(15.0, abs=1e-4)
    assert np.isinf(cast(world, (0, 0, 1.5), (1, 0, 0))[0])


def test_interior_wall_and_its_gap():
    world = make_world("box", interior_wall=True)
    assert cast(world, (-5, -5, 0.5), (1, 0, 0)) == pytest.approx((4.9, CLASS_ID["wall"]), abs=1e-4)
    assert cast(world, (-5, 8, 0.5), (1, 0, 0))[0] == pytest.approx(15.0, abs=1e-4)  # through the 4 m gap


def test_mud_is_flat_at_ground_height_with_exact_borders():
    world = make_world("box", mud=(2.0, -6.0, 6.0, -2.0))
    xy = np.array([[4.0, -4.0], [2.05, -4.0], [1.95, -4.0], [4.0, -1.95], [5.95, -5.95]])
    z, cls = world.surface_below(xy, 1.0)
    assert np.allclose(z, 0.0, atol=1e-6)
    assert cls.tolist() == [CLASS_ID[c] for c in ("mud", "mud", "ground", "ground", "mud")]
    assert world.class_areas()["mud"] == pytest.approx(16.0)


def test_known_point_lands_on_its_pixel():
    """Level camera at 0.9 m facing the +x wall 15 m away: the wall's foot is at row cy + f h / d."""
    world = make_world("box")
    width, height = 320, 240
    rgb, depth, labels = pinhole_frames(world, (-5.0, -5.0, 0.9), 0.0, width, height, 90.0)
    f = width / 2  # 90 degree field of view
    foot = height / 2 + f * 0.9 / 15.0  # 129.6
    column = width // 2
    assert labels[int(np.floor(foot)) - 1, column] == CLASS_ID["wall"]
    assert labels[int(np.ceil(foot)) + 1, column] == CLASS_ID["ground"]
    assert depth[height // 2, column] == pytest.approx(15.0, abs=0.06)  # pixel centre 0.5 px off axis
    top = height / 2 - f * (2.0 - 0.9) / 15.0  # wall top edge, sky above it
    assert labels[int(np.floor(top)) - 1, column] == CLASS_ID["none"]
    assert labels[int(np.ceil(top)) + 1, column] == CLASS_ID["wall"]
    assert rgb.shape == (height, width, 3)


def test_box_meta_promises():
    world = make_world("box", interior_wall=True, mud=True)
    assert world.meta["classes"] == ["ground", "wall", "mud"]
    assert world.meta["region"] == [-10.0, -10.0, 10.0, 10.0]
    assert world.spawn == (-5.0, -5.0, 0.0)
