"""External meshes: up axis honoured, extents as documented, labels by name or slope, usable spawn."""

import numpy as np
import pytest
import trimesh

from schemas.classes import CLASS_ID
from sim_bridge.mesh_import import _class_from_names, load_mesh
from sim_bridge.worlds import load_world
from sim_bridge.worlds.topdown import DRIVABLE, top_down

COS30 = np.cos(np.radians(30))


def floor_under_spawn(world):
    x, y, _ = world.spawn
    raster = top_down(world, resolution=0.2, bounds=[x - 0.1, y - 0.1, x + 0.1, y + 0.1])
    z = raster.z[0, 0]
    ranges, classes, faces = world.raycast(np.array([[x, y, z + 0.5]]), np.array([[0.0, 0.0, -1.0]]))
    return z, classes[0], world.mesh.face_normals[faces[0]]


def test_pittsburgh_mine_is_z_up_despite_the_meshlab_header(meshes):
    mine = load_mesh(meshes / "pittsburgh_mine.dae")  # MeshLab writes Y_UP whatever the data
    assert mine.meta["up_axis"] == "Z" and "says Y" in mine.meta["up_axis_source"]
    ex, ey, ez = mine.mesh.extents
    assert ex == pytest.approx(252, rel=0.03) and ey == pytest.approx(327, rel=0.03) and ez < 5
    z, cls, normal = floor_under_spawn(mine)
    assert cls in DRIVABLE and normal[2] > 0.99  # the floor faces up
    assert mine.meta["classes"] == ["ground", "wall"]
    # floor-like faces are ground, steep faces wall
    nz = mine.mesh.face_normals[:, 2]
    assert (mine.face_class[nz > COS30] == CLASS_ID["ground"]).all()
    assert (mine.face_class[np.abs(nz) < 0.5] == CLASS_ID["wall"]).all()
    # the floor slab's underside has nothing below it, so it is ground and not ceiling
    assert (mine.face_class[nz < -COS30] == CLASS_ID["ground"]).all()


def test_pittsburgh_mine_forced_y_up_stands_on_end(meshes):
    tilted = load_mesh(meshes / "pittsburgh_mine.dae", up_axis="Y")
    assert tilted.meta["up_axis_source"] == "argument"
    assert tilted.mesh.extents[2] == pytest.approx(327, rel=0.03)


def test_inspection_world_names_and_slopes(meshes):
    site = load_world(str(meshes / "inspection_world.dae"))
    assert site.meta["up_axis"] == "Z" and site.meta["up_axis_source"] == "file"
    ex, ey, _ = site.mesh.extents
    assert ex == pytest.approx(64, rel=0.05) and ey == pytest.approx(100, rel=0.05)
    z, cls, normal = floor_under_spawn(site)
    assert cls in DRIVABLE and normal[2] > COS30
    # material ConcreteWall001_3K labels its geometries wall, whatever their slope
    walls = site.face_class == CLASS_ID["wall"]
    assert (site.mesh.face_normals[walls][:, 2] > COS30).any()
    assert {"ground", "wall"} <= set(site.meta["classes"])


def test_obstacle_world_stl_defaults_to_z_up(meshes):
    course = load_mesh(meshes / "obstacle_world.stl")
    assert course.meta["up_axis"] == "Z"
    ex, ey, _ = course.mesh.extents
    assert ex == pytest.approx(12, rel=0.05) and ey == pytest.approx(8, rel=0.05)
    z, cls, normal = floor_under_spawn(course)
    assert cls == CLASS_ID["ground"] and normal[2] > COS30
    region = course.meta["region"]
    assert region[2] - region[0] > 6 and region[3] - region[1] > 4


def test_collada_up_axis_header_is_honoured(tmp_path):
    box = trimesh.creation.box((4.0, 2.0, 3.0))  # either header is plausible for this shape
    text = trimesh.exchange.dae.export_collada(box)
    text = text.decode() if isinstance(text, bytes) else text
    (tmp_path / "y.dae").write_text(text)
    (tmp_path / "z.dae").write_text(text.replace("Y_UP", "Z_UP"))
    assert load_mesh(tmp_path / "y.dae").mesh.extents == pytest.approx([4.0, 3.0, 2.0])
    assert load_mesh(tmp_path / "z.dae").mesh.extents == pytest.approx([4.0, 2.0, 3.0])


def test_gltf_is_y_up_and_names_label(tmp_path):
    pond = trimesh.creation.box((4.0, 0.2, 4.0))  # flat in the file's x-z plane (y up)
    rock = trimesh.creation.box((1.0, 1.0, 1.0))
    rock.apply_translation((0.0, 0.6, 0.0))
    scene = trimesh.Scene()
    scene.add_geometry(pond, geom_name="MudPond", node_name="MudPond")
    scene.add_geometry(rock, geom_name="boulder_01", node_name="boulder_01")
    path = tmp_path / "site.glb"
    path.write_bytes(scene.export(file_type="glb"))
    world = load_mesh(path)
    assert world.meta["up_axis"] == "Y"
    assert world.mesh.extents == pytest.approx([4.0, 4.0, 1.2])
    assert set(world.meta["classes"]) == {"mud", "rock"}


def test_obj_up_axis_argument_and_scale(tmp_path):
    plane = trimesh.creation.box((10.0, 0.1, 6.0))
    path = tmp_path / "floor.obj"
    plane.export(path)
    world = load_mesh(path, up_axis="Y", scale=0.5)
    assert world.mesh.extents == pytest.approx([5.0, 3.0, 0.05], abs=1e-6)
    z, cls, normal = floor_under_spawn(world)
    assert cls == CLASS_ID["ground"] and normal[2] > 0.99


@pytest.mark.parametrize(
    ("names", "cls"),
    [
        (["ConcreteWall001_3K"], "wall"),
        (["indoor_wall"], "wall"),  # "indoor" is not a door
        (["Door.003"], "door"),
        (["TreeTrunk"], "tree_trunk"),
        (["water_surface"], "mud"),
        (["HikingTrail"], "trail"),
        (["road_01", "asphalt"], "ground"),
        (["Rocks"], "rock"),
        (["StopSign"], "sign"),
        (["Cube.044", None], None),
    ],
)
def test_name_keywords(names, cls):
    assert _class_from_names(names) == (CLASS_ID[cls] if cls else -1)


def test_bad_up_axis_is_refused(meshes):
    with pytest.raises(ValueError):
        load_mesh(meshes / "obstacle_world.stl", up_axis="W")
