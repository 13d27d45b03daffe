"""Meshes made wrong on purpose load with no flags: up axis from the data, labels from shape, spawn inside."""

import logging
import re

import numpy as np
import pytest
import trimesh

from schemas.classes import CLASS_ID
from sim_bridge.mesh_geometry import HEADROOM, choose_up, rotation_to_z_up
from sim_bridge.mesh_import import load_mesh
from sim_bridge.worlds.topdown import DRIVABLE, drivable_mask, top_down

from .conftest import built

# world points (x, y, z) -> file points with the world's up along the named file axis
TURNS = {
    "+Y": np.array([[1.0, 0, 0], [0, 0, 1], [0, -1, 0]]),
    "-Y": np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]]),
    "-X": np.array([[0.0, 0, -1], [0, 1, 0], [1, 0, 0]]),
    "+Z": np.eye(3),
}


def write(world, turn: str, path, name: str) -> None:
    """``world`` turned by ``turn``, as one geometry called ``name``; Collada files say Z_UP."""
    mesh = trimesh.Trimesh(world.mesh.vertices @ TURNS[turn].T, world.mesh.faces, process=False)
    if path.suffix == ".dae":
        text = trimesh.exchange.dae.export_collada(mesh)
        text = text.decode() if isinstance(text, bytes) else text
        path.write_text(re.sub(r'name="[0-9a-f]{32}"', f'name="{name}"', text.replace("Y_UP", "Z_UP")))
        return
    scene = trimesh.Scene()
    scene.add_geometry(mesh, geom_name=name, node_name=name)
    data = scene.export(file_type=path.suffix[1:])
    path.write_bytes(data if isinstance(data, bytes) else data.encode())


def drivable_area(world) -> float:
    return float(drivable_mask(top_down(world, resolution=0.5)).sum() * 0.25)


@pytest.mark.parametrize(
    ("name", "turn", "suffix", "claimed", "up"),
    [
        ("mine", "+Y", ".dae", "Z", "Y"),  # a Blender export: says Z_UP, holds Y-up data
        ("mine", "-Y", ".dae", "Z", "-Y"),
        ("indoor", "+Y", ".obj", "Z", "Y"),
        ("campus", "-X", ".glb", "Y", "-X"),
        ("forest_trail", "+Z", ".glb", "Y", "Z"),
    ],
)
def test_a_turned_mesh_named_after_one_part_loads_right(tmp_path, caplog, name, turn, suffix, claimed, up):
    truth = built(name)
    path = tmp_path / f"{name}{suffix}"
    write(truth, turn, path, f"{name.title()}_doors")
    with caplog.at_level(logging.WARNING, "sge.sim_bridge.mesh_import"):
        world = load_mesh(path)
    assert world.meta["up_axis"] == up
    assert f"says {claimed}" in world.meta["up_axis_source"] and f"flat along {up[-1]}" in caplog.text
    assert world.mesh.extents[2] == pytest.approx(truth.mesh.extents[2], abs=1e-3)  # glTF keeps float32
    assert sorted(world.mesh.extents[:2]) == pytest.approx(sorted(truth.mesh.extents[:2]), abs=1e-3)
    # the one name says door; it holds the whole site's floor, so shape decides
    assert "door" not in world.meta["classes"]
    (decision,) = world.meta["names"]
    assert decision.named == "door" and not decision.kept
    assert drivable_area(world) >= 0.95 * drivable_area(truth)
    x, y, _ = world.spawn
    raster = top_down(world, resolution=0.2, bounds=[x - 0.1, y - 0.1, x + 0.1, y + 0.1])
    assert raster.cls[0, 0] in DRIVABLE
    if "ceiling" in truth.meta["classes"] and name == "mine":  # inside the tunnels, under their roof
        ranges, classes, _ = world.raycast(np.array([[x, y, raster.z[0, 0] + 0.5]]), np.array([[0.0, 0, 1]]))
        assert ranges[0] < 5 and classes[0] == CLASS_ID["ceiling"]


def test_the_claim_stands_when_the_data_agree():
    mine = built("mine")
    assert choose_up(mine.mesh, "Z", "file") == ("Z", "file")
    # one corridor has more wall than floor, but it is not flat along its width: the claim stands
    corridor = trimesh.creation.box((48.0, 2.5, 2.8))
    assert choose_up(corridor, "Z", "file")[0] == "Z"


def test_an_upside_down_terrain_is_turned_over():
    terrain = trimesh.creation.box((50.0, 50.0, 1.0))
    terrain = trimesh.Trimesh(terrain.vertices, terrain.faces[terrain.face_normals[:, 2] > -0.5])  # no underside
    flipped = trimesh.Trimesh(terrain.vertices * [1, -1, -1], terrain.faces)  # half a turn about x
    axis, reason = choose_up(flipped, "Z", "file")
    assert axis == "-Z" and "upside down" in reason
    assert rotation_to_z_up("-Z") @ [0, 0, -1] == pytest.approx([0, 0, 1])


def test_names_that_fit_their_shape_are_kept_and_others_refused(tmp_path):
    floor = trimesh.creation.box((20.0, 20.0, 0.2)).subdivide_to_size(1.0)  # faces are labelled one by one
    slab = trimesh.creation.box((6.0, 0.2, 3.0))  # a road that stands upright is not a road
    slab.apply_translation((0, 5, 1.6))
    table = trimesh.creation.box((2.0, 2.0, 0.05))
    table.apply_translation((-5, -5, 0.1 + HEADROOM / 2))
    door = trimesh.creation.box((1.0, 0.05, 2.0))
    door.apply_translation((5, -5, 1.1))
    scene = trimesh.Scene()
    lawn = trimesh.creation.box((4.0, 4.0, 0.1))
    lawn.apply_translation((5, 5, 0.15))
    parts = ((floor, "Slab"), (lawn, "Lawn"), (slab, "Road_Slab"), (table, "Table"), (door, "Door.001"))
    for mesh, name in parts:
        scene.add_geometry(mesh, geom_name=name, node_name=name)
    path = tmp_path / "room.glb"
    path.write_bytes(scene.export(file_type="glb"))
    world = load_mesh(path, up_axis="Z")
    kept = {d.name: d.kept for d in world.meta["names"]}
    assert kept == {"Lawn": True, "Road_Slab": False, "Door.001": True}

    def class_at(x, y, z):
        _, classes, _ = world.raycast(np.array([[x, y, z]]), np.array([[0.0, 0, -1]]))
        return classes[0]

    assert class_at(0, 0, 5) == CLASS_ID["ground"] and class_at(5, 5, 5) == CLASS_ID["grass"]
    assert class_at(-5, -5, 0.12 + HEADROOM / 2 - 0.1) == CLASS_ID["wall"]  # the floor under the table
    _, classes, _ = world.raycast(np.array([[0.0, 0, 1.5]]), np.array([[0.0, 1, 0]]))
    assert classes[0] == CLASS_ID["wall"] and CLASS_ID["door"] in world.face_class
