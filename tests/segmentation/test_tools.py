"""``sge seg dataset / train / eval`` end to end on small inputs: split by seed, resumable, scored."""

import json
import re

import numpy as np
import pytest

from app.seg import dataset, evaluate, train
from app.seg.scores import binary_iou, confusion, iou, mean_iou
from schemas.classes import CLASS_ID, CLASSES
from services.segmentation import weights
from sim_bridge.config import CameraSettings
from sim_bridge.render import DEFAULT_LOOK, random_look
from sim_bridge.sensors import Camera, base_matrix
from sim_bridge.worlds import make_world


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("data")
    argv = ["--out", str(out), "--worlds", "box", "indoor", "--train-seeds", "2", "--val-seeds", "1", "--frames", "4",
            "--width", "96", "--height", "72"]
    assert dataset.main(argv) == 0
    return out


def test_the_dataset_is_split_by_world_seed(small_dataset):
    manifest = json.loads((small_dataset / "manifest.json").read_text())
    seeds = {split: {(s["world"], s["seed"]) for s in manifest["shards"] if s["split"] == split} for split in ("train", "val")}
    assert seeds["train"] == {("box", 1000), ("box", 1001), ("indoor", 1000), ("indoor", 1001)}
    assert seeds["val"] == {("box", 2000), ("indoor", 2000)}
    rgb = np.load(small_dataset / "train/indoor-1000.rgb.npy")
    labels = np.load(small_dataset / "train/indoor-1000.labels.npy")
    assert rgb.shape == (4, 72, 96, 3) and labels.shape == (4, 72, 96) and labels.max() < len(CLASSES)
    assert manifest["classes"] == list(CLASSES) and manifest["pixels"]["wall"] > 0


def test_a_rerun_into_the_same_folder_keeps_its_shards(small_dataset):
    before = (small_dataset / "train/box-1000.rgb.npy").stat().st_mtime_ns
    argv = ["--out", str(small_dataset), "--worlds", "box", "indoor", "--train-seeds", "2", "--val-seeds", "1",
            "--frames", "4", "--width", "96", "--height", "72"]
    assert dataset.main(argv) == 0
    assert (small_dataset / "train/box-1000.rgb.npy").stat().st_mtime_ns == before


def test_another_look_changes_colours_not_labels():
    world = make_world("campus", seed=1)
    camera = Camera(CameraSettings(width=64, height=48))
    pose = base_matrix(*world.spawn[:2], 0.0, world.spawn[2])
    a = camera.render(world, pose, None, DEFAULT_LOOK)
    b = camera.render(world, pose, None, random_look(np.random.default_rng(3)))
    assert np.array_equal(a.labels, b.labels)
    assert np.abs(a.rgb.astype(int) - b.rgb.astype(int)).mean() > 3


def test_rare_classes_are_favoured_when_asked():
    world = make_world("box", seed=1, mud=True)
    base, plain = CameraSettings(width=64, height=48), dataset.Variation(enabled=False)
    _, random_frames = dataset.render_shard(world, 12, base, plain, np.random.default_rng(0))
    _, favoured = dataset.render_shard(world, 12, base, plain, np.random.default_rng(0), rare_share=0.5)
    mud = CLASS_ID["mud"]
    assert (favoured == mud).sum() > (random_frames == mud).sum()


def test_seed_ranges_parse_and_refuse_nonsense():
    assert dataset.seed_range("3-5") == range(3, 6) and dataset.seed_range("7") == range(7, 8)
    for bad in ("5-3", "a-b"):
        with pytest.raises(Exception, match="seed"):
            dataset.seed_range(bad)


def test_training_writes_weights_a_card_and_a_curve_and_resumes(small_dataset, tmp_path, capsys):
    out = tmp_path / "train"
    common = ["--data", str(small_dataset), "--out", str(out), "--batch", "2", "--crop", "64", "48", "--width", "0.5",
              "--val-every", "3", "--threads", "1"]
    assert train.main([*common, "--steps", "6", "--max-minutes", "1e-9"]) == 0  # stops after its first step
    first = json.loads((out / "history.json").read_text())
    assert first["step"] == 1 and "stopped by --max-minutes" in capsys.readouterr().out
    assert train.main([*common, "--steps", "6", "--resume"]) == 0
    history = json.loads((out / "history.json").read_text())
    assert history["step"] == 6 and [s for s, _ in history["loss"]] == list(range(1, 7))
    net, info = weights.load(out / "fast_scnn.pt", CLASSES)
    assert info["steps"] == 6 and (out / "fast_scnn.loss.png").stat().st_size > 0
    card = (out / "fast_scnn.md").read_text()
    assert "Classes (13" in card and "train seeds 1000-1001" in card and "sge seg train" in card
    assert train.main([*common, "--steps", "9", "--resume"]) == 2  # another plan than the checkpoint's


def test_training_refuses_a_folder_without_a_dataset(tmp_path, capsys):
    assert train.main(["--data", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "make one with `sge seg dataset" in capsys.readouterr().out


def test_scores_from_a_known_confusion():
    truth = np.array([0, 0, 1, 1, 2, 2])
    pred = np.array([0, 1, 1, 1, 2, 0])
    conf = confusion(truth, pred, 4)
    np.testing.assert_allclose(iou(conf)[:3], [1 / 3, 2 / 3, 1 / 2])
    assert np.isnan(iou(conf)[3]) and mean_iou(conf) == pytest.approx((1 / 3 + 2 / 3 + 1 / 2) / 3)
    assert binary_iou(conf, np.array([False, True, True, False])) == pytest.approx(3 / 5)


@pytest.mark.parametrize("world", ["box", "tests/data/meshes/obstacle_world.stl"])
def test_eval_prints_scores_and_writes_its_pictures(world, tmp_path, capsys):
    assert evaluate.main(["--world", world, "--seeds", "0-1", "--frames", "2", "--out", str(tmp_path)]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    match = re.fullmatch(r"mIoU=(\d\.\d{4}) trav_iou=(\d\.\d{4}) frames=4", last)
    assert match, last
    scores = json.loads((tmp_path / "scores.json").read_text())
    assert scores["miou"] == pytest.approx(float(match[1]), abs=1e-4) and scores["frames"] == 4
    assert (tmp_path / "confusion.png").stat().st_size > 0 and (tmp_path / "worst.png").stat().st_size > 0


def test_eval_of_an_unknown_world_is_an_error(tmp_path, capsys):
    assert evaluate.main(["--world", "atlantis", "--seeds", "0", "--frames", "1", "--out", str(tmp_path)]) == 2
    assert "atlantis" in capsys.readouterr().out
