"""Weights files: made by training, refused with a reason when missing, corrupt or for other classes."""

import numpy as np
import pytest
import torch

from schemas.classes import CLASSES
from services.segmentation import weights
from services.segmentation.config import DEFAULT_WEIGHTS
from services.segmentation.network import FastSCNN


def test_the_committed_weights_load_for_the_schema_classes_and_are_small():
    net, info = weights.load(DEFAULT_WEIGHTS, CLASSES)
    assert DEFAULT_WEIGHTS.stat().st_size <= 10e6
    assert net.classifier[-1].out_channels == len(CLASSES) and not net.training
    assert info["steps"] > 0 and 0 < info["val"]["miou"] <= 1
    assert DEFAULT_WEIGHTS.with_suffix(".md").is_file()  # the model card beside them


def test_save_then_load_gives_the_same_network(tmp_path):
    torch.manual_seed(0)
    net = FastSCNN(len(CLASSES), width=0.5).eval()
    weights.save(tmp_path / "w.pt", net, list(CLASSES), 0.5, {"steps": 1})
    loaded, info = weights.load(tmp_path / "w.pt", CLASSES)
    x = torch.rand(1, 3, 40, 56)
    with torch.no_grad():
        np.testing.assert_array_equal(net(x).numpy(), loaded(x).numpy())
    assert info == {"steps": 1}


def test_a_missing_file_names_the_command_that_makes_one(tmp_path):
    with pytest.raises(weights.WeightsError, match="sge seg train"):
        weights.load(tmp_path / "none.pt", CLASSES)


@pytest.mark.parametrize("content", [b"", b"not a torch file at all", None])
def test_a_corrupt_or_foreign_file_is_refused_with_a_reason(tmp_path, content):
    path = tmp_path / "w.pt"
    if content is None:
        torch.save({"something": torch.zeros(2)}, path)  # a torch file, not ours
    else:
        path.write_bytes(content)
    with pytest.raises(weights.WeightsError, match="sge seg train"):
        weights.load(path, CLASSES)


def test_a_truncated_weights_file_is_refused(tmp_path):
    path = tmp_path / "w.pt"
    path.write_bytes(DEFAULT_WEIGHTS.read_bytes()[:100_000])
    with pytest.raises(weights.WeightsError, match="cannot read"):
        weights.load(path, CLASSES)


def test_weights_for_another_class_table_are_refused_naming_the_difference(tmp_path):
    other = list(CLASSES)
    other[6] = "water"
    weights.save(tmp_path / "w.pt", FastSCNN(len(other), width=0.25), other, 0.25, {})
    with pytest.raises(weights.WeightsError, match="class 6 is 'water' in the file, 'mud' here"):
        weights.load(tmp_path / "w.pt", CLASSES)
    weights.save(tmp_path / "w.pt", FastSCNN(3, width=0.25), ["none", "ground", "wall"], 0.25, {})
    with pytest.raises(weights.WeightsError, match="3 classes in the file, 13 expected"):
        weights.load(tmp_path / "w.pt", CLASSES)
