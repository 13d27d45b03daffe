import json

import cv2
import numpy as np

from schemas.classes import CLASS_ID, CLASSES
from sim_bridge.dataset import main, render_frames
from sim_bridge.worlds import make_world


def test_render_frames_at_drivable_poses():
    frames = render_frames(make_world("box", 0, size=20.0, mud=True), 4, 64, 48, seed=2)
    assert len(frames) == 4
    for rgb, depth, labels, info in frames:
        assert rgb.data.shape == (48, 64, 3) and depth.data.shape == (48, 64) and labels.data.shape == (48, 64)
        assert labels.classes == list(CLASSES) and (info.width, info.height) == (64, 48)
        assert (labels.data == CLASS_ID["ground"]).any() or (labels.data == CLASS_ID["mud"]).any()
        assert set(np.unique(labels.data)) <= {CLASS_ID[c] for c in ("none", "ground", "mud", "wall")}


def test_dataset_command_writes_images_depth_and_split(tmp_path):
    out = tmp_path / "ds"
    assert main(["--world", "box", "--frames", "5", "--out", str(out), "--width", "40", "--height", "30"]) == 0
    for i in range(5):
        rgb = cv2.imread(str(out / "rgb" / f"{i:05d}.png"))
        labels = cv2.imread(str(out / "labels" / f"{i:05d}.png"), cv2.IMREAD_UNCHANGED)
        mm = cv2.imread(str(out / "depth" / f"{i:05d}.png"), cv2.IMREAD_UNCHANGED)
        metres = np.load(out / "depth" / f"{i:05d}.npy")
        assert rgb.shape == (30, 40, 3) and labels.dtype == np.uint8 and mm.dtype == np.uint16
        np.testing.assert_allclose(mm / 1000.0, metres, atol=6e-4)
    info = json.loads((out / "camera_info.json").read_text())
    assert info["width"] == 40 and info["classes"] == list(CLASSES) and info["fx"] > 0
    train = (out / "train.txt").read_text().split()
    val = (out / "val.txt").read_text().split()
    assert len(val) == 1 and sorted(train + val) == [f"{i:05d}" for i in range(5)]
    assert main(["--world", "nowhere", "--frames", "1", "--out", str(out)]) == 2
