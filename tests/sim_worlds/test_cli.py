"""`sge sim view` writes the pictures and prints class areas; `sge sim dataset` delegates."""

import sys
import types

import numpy as np
from PIL import Image

from sim_bridge import cli

from .conftest import built
from .test_mesh_wrong import write


def test_view_world_writes_topdown_and_camera_triple(tmp_path, capsys):
    assert cli.main(["view", "--world", "box", "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "ground" in printed and "wall" in printed and "m^2" in printed
    for suffix in ("topdown", "camera", "rgb", "depth", "labels"):
        assert (tmp_path / f"box_seed0_{suffix}.png").is_file()
    labels = np.asarray(Image.open(tmp_path / "box_seed0_labels.png"))
    depth = np.asarray(Image.open(tmp_path / "box_seed0_depth.png"))
    assert labels.shape == depth.shape and set(np.unique(labels)) >= {1, 8}  # ground and wall seen
    assert depth.max() > 1000  # millimetres


def test_view_mesh_prints_its_class_areas(tmp_path, capsys, meshes):
    assert cli.main(["view", "--mesh", str(meshes / "obstacle_world.stl"), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "up axis Z" in printed and "ground" in printed
    assert (tmp_path / "obstacle_world_topdown.png").is_file()


def test_view_mesh_prints_why_it_chose_the_up_axis_and_the_labels(tmp_path, capsys):
    path = tmp_path / "mine.dae"
    write(built("mine"), "+Y", path, "Mine_doors")
    assert cli.main(["view", "--mesh", str(path), "--out", str(tmp_path)]) == 0
    printed = capsys.readouterr().out
    assert "up axis Y (the file says Z, but the data are flat along Y" in printed
    assert "name 'Mine_doors' says door: it holds 100% of the site's floor, refused, labelled by shape" in printed
    assert cli.main(["view", "--mesh", str(path), "--up-axis", "z", "--out", str(tmp_path)]) == 0
    assert "up axis Z (argument)" in capsys.readouterr().out


def test_view_missing_or_empty_mesh_is_an_error_not_a_crash(tmp_path, capsys):
    assert cli.main(["view", "--mesh", str(tmp_path / "nope.obj"), "--out", str(tmp_path)]) == 2
    empty = tmp_path / "empty.obj"
    empty.write_text("# nothing\n")
    assert cli.main(["view", "--mesh", str(empty), "--out", str(tmp_path)]) == 2
    assert "no triangles" in capsys.readouterr().out


def test_dataset_delegates_its_arguments(monkeypatch):
    seen = []
    fake = types.ModuleType("sim_bridge.dataset")
    fake.main = lambda argv: seen.append(argv) or 0
    monkeypatch.setitem(sys.modules, "sim_bridge.dataset", fake)
    assert cli.main(["dataset", "--world", "campus", "--count", "3"]) == 0
    assert seen == [["--world", "campus", "--count", "3"]]
