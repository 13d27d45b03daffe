"""Every generator: watertight enough, labels cover the promise, spawn drivable, seeded."""

import numpy as np
import pytest

from schemas.classes import CLASS_ID, CLASSES
from sim_bridge.worlds import WORLDS, make_world
from sim_bridge.worlds.topdown import DRIVABLE, top_down

from .conftest import built

GENERATED = [w for w in WORLDS if w != "box"]
CLOSED = ["box", "mine", "indoor"]


@pytest.mark.parametrize("name", WORLDS)
def test_labels_cover_the_promised_classes(name):
    world = built(name)
    present = {CLASSES[c] for c in np.unique(world.face_class)}
    assert set(world.meta["classes"]) <= present
    assert all(world.class_areas()[c] > 1.0 for c in world.meta["classes"])


@pytest.mark.parametrize("name", WORLDS)
def test_no_holes_in_the_floor(name):
    """Looking down (through ceilings) over the region finds a surface nearly everywhere."""
    world = built(name)
    raster = top_down(world, resolution=0.5, bounds=world.meta["region"])
    assert np.isfinite(raster.z).mean() > 0.999
    assert np.isin(raster.cls, DRIVABLE + (CLASS_ID["mud"],)).mean() > 0.5


@pytest.mark.parametrize("name", WORLDS)
def test_spawn_is_on_drivable_ground_with_room_around(name):
    world = built(name)
    x, y, _ = world.spawn
    xmin, ymin, xmax, ymax = world.meta["region"]
    assert xmin <= x <= xmax and ymin <= y <= ymax
    raster = top_down(world, resolution=0.25, bounds=[x - 0.125, y - 0.125, x + 0.125, y + 0.125])
    assert raster.cls[0, 0] in DRIVABLE
    yaws = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    dirs = np.column_stack([np.cos(yaws), np.sin(yaws), np.zeros_like(yaws)])
    ranges, _, _ = world.raycast(np.array([[x, y, raster.z[0, 0] + 0.5]]), dirs)
    assert ranges.min() > 1.0


@pytest.mark.parametrize("name", CLOSED)
def test_walls_stop_horizontal_rays_in_closed_worlds(name):
    world = built(name)
    x, y, _ = world.spawn
    yaws = np.linspace(0, 2 * np.pi, 360, endpoint=False)
    dirs = np.column_stack([np.cos(yaws), np.sin(yaws), np.zeros_like(yaws)])
    ranges, classes, _ = world.raycast(np.array([[x, y, 1.0]]), dirs)
    assert np.isfinite(ranges).all()
    assert ranges.max() < np.hypot(*world.mesh.extents[:2])


@pytest.mark.parametrize("name", WORLDS)
def test_same_seed_same_world(name):
    a, b = make_world(name, seed=7), make_world(name, seed=7)
    assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
    assert np.array_equal(a.mesh.faces, b.mesh.faces)
    assert np.array_equal(a.face_class, b.face_class)
    assert a.spawn == b.spawn


@pytest.mark.parametrize("name", GENERATED)
def test_another_seed_another_world(name):
    a, b = built(name, 0), built(name, 1)
    same_shape = a.mesh.vertices.shape == b.mesh.vertices.shape
    assert not (
        same_shape
        and np.array_equal(a.mesh.vertices, b.mesh.vertices)
        and np.array_equal(a.face_class, b.face_class)
    )


@pytest.mark.parametrize("name", WORLDS)
def test_faces_are_not_degenerate_and_counts_moderate(name):
    world = built(name)
    assert len(world.mesh.faces) < 60_000
    assert (world.mesh.area_faces > 1e-8).mean() > 0.999


@pytest.mark.parametrize("name, seed", [("forest_trail", 1006), ("indoor", 1014), ("indoor", 1039)])
def test_seeds_that_once_failed_build(name, seed):
    """A trailhead beside a junction (a two-point trail) and a last room too narrow for its door."""
    world = make_world(name, seed=seed)
    assert len(world.mesh.faces) > 0
