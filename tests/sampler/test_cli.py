"""``sge sampler explain`` on a saved frame: the panels, U.npy and P.npy, from PNG or .npy inputs."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from schemas import CameraInfo
from schemas.classes import CLASS_ID, CLASSES
from services.sampler.cli import main
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler

from . import reference

ROLES = Path(__file__).parents[2] / "deploy" / "config" / "sampler_roles.yaml"


@pytest.fixture
def frame(tmp_path):
    labels = np.full((30, 40), CLASS_ID["ground"], np.uint8)
    labels[:8] = CLASS_ID["none"]
    labels[15:20, 5:12] = CLASS_ID["rock"]
    labels[10:14, 30:33] = CLASS_ID["sign"]
    labels[20:, 25:] = CLASS_ID["grass"]
    depth_mm = np.tile(np.linspace(500, 9000, 30)[:, None], (1, 40)).astype(np.uint16)
    depth_mm[:8] = 0
    cv2.imwrite(str(tmp_path / "labels.png"), labels)
    cv2.imwrite(str(tmp_path / "depth.png"), depth_mm)
    np.save(tmp_path / "depth.npy", depth_mm / 1000.0)
    (tmp_path / "K.json").write_text(json.dumps({"fx": 30.0, "fy": 30.0, "cx": 19.5, "cy": 14.5}))
    (tmp_path / "K.yaml").write_text(yaml.safe_dump({"K": [[30.0, 0, 19.5], [0, 30.0, 14.5], [0, 0, 1]]}))
    return tmp_path, labels, depth_mm.astype(np.float32) / 1000.0


@pytest.mark.parametrize("depth_file, intrinsics", [("depth.png", "K.json"), ("depth.npy", "K.yaml")])
def test_explain_writes_panels_U_and_P(frame, depth_file, intrinsics):
    folder, labels, depth = frame
    out = folder / "out"
    argv = ["explain", "--labels", str(folder / "labels.png"), "--depth", str(folder / depth_file),
            "--intrinsics", str(folder / intrinsics), "--roles", str(ROLES), "--out", str(out), "--seed", "3"]
    assert main(argv) == 0
    U, P = np.load(out / "U.npy"), np.load(out / "P.npy")
    camera = CameraInfo(width=40, height=30, fx=30.0, fy=30.0, cx=19.5, cy=14.5)
    config = SamplerConfig.load(ROLES)
    np.testing.assert_allclose(U, Sampler(config).utility_map(labels, depth, list(CLASSES), camera), rtol=1e-6)
    np.testing.assert_allclose(U, reference.utility(labels, depth, list(CLASSES), config, (0.1, 20.0)), rtol=1e-5, atol=1e-4)
    assert abs(P.sum() - 1) < 1e-9 and (P[labels == CLASS_ID["rock"]] == 0).all()
    panels = cv2.imread(str(out / "panels.png"))
    assert panels.shape == (30, 120, 3)
    samples = json.loads((out / "samples.json").read_text())
    assert len(samples["pixels_uv"]) == 8
    assert all(U[v, u] > 0 for u, v in samples["pixels_uv"])


def test_roles_file_can_name_the_ids(frame, tmp_path):
    folder, _, _ = frame
    labels = np.array([[0, 0, 1], [0, 0, 1]], np.uint8)
    cv2.imwrite(str(tmp_path / "two.png"), labels)
    np.save(tmp_path / "two_depth.npy", np.full((2, 3), 4.0))
    roles = tmp_path / "roles.yaml"
    roles.write_text(yaml.safe_dump({"class_names": ["floor", "lava"], "roles": {"floor": "traversable", "lava": "obstacle"}}))
    argv = ["explain", "--labels", str(tmp_path / "two.png"), "--depth", str(tmp_path / "two_depth.npy"),
            "--intrinsics", str(folder / "K.json"), "--roles", str(roles), "--out", str(tmp_path / "o")]
    assert main(argv) == 0
    U = np.load(tmp_path / "o" / "U.npy")
    assert U[0, 0] == pytest.approx(3 * 3 + 8 * 4.0 - 5 / (2 * 0.955) ** 2, rel=1e-6) and U[0, 2] == 0


def test_bad_inputs_exit_2_with_a_message(frame, capsys):
    folder, _, _ = frame
    cv2.imwrite(str(folder / "rgb.png"), np.zeros((30, 40, 3), np.uint8))
    base = ["explain", "--depth", str(folder / "depth.png"), "--intrinsics", str(folder / "K.json"), "--roles", str(ROLES),
            "--out", str(folder / "o")]
    assert main(base + ["--labels", str(folder / "rgb.png")]) == 2
    assert "one channel" in capsys.readouterr().err
    cv2.imwrite(str(folder / "small.png"), np.zeros((10, 10), np.uint8))
    assert main(base + ["--labels", str(folder / "small.png")]) == 2
    assert "differ in size" in capsys.readouterr().err
