"""SegmentationNode on the in-memory bus: labels with the frame's stamp, the newest frame only, bad frames dropped."""

import os
import subprocess
import sys

import numpy as np
import pytest

from schemas import CameraInfo, Header, LabelImage, RgbImage
from schemas.classes import CLASSES
from schemas.keys import CAMERA_INFO, LABELS, LABELS_GT, RGB
from services.segmentation.config import SegmentationConfig
from services.segmentation.node import SegmentationNode
from services.segmentation.weights import WeightsError
from sge.bus import MemoryHub
from tests.segmentation.conftest import pixel_accuracy


class Rig:
    def __init__(self, **config):
        self.hub = MemoryHub()
        self.node = SegmentationNode(self.hub.bus(), SegmentationConfig(**config))
        self.driver = self.hub.bus()
        self.labels: list[LabelImage] = []
        self.driver.subscribe(LABELS, self.labels.append)

    def send(self, topic, msg, drain=True):
        self.driver.publish(topic, msg)
        if drain:
            self.hub.drain()


def rgb_message(data: np.ndarray, stamp: float, seq: int) -> RgbImage:
    return RgbImage(header=Header(stamp=stamp, frame_id="camera", seq=seq), data=data)


@pytest.fixture
def rig():
    return Rig(mode="model", backend="eager", threads=1)


def test_labels_carry_the_rgb_frames_stamp_and_sequence_number(rig, frames):
    rgb, _, truth, info = frames[0]
    rig.send(CAMERA_INFO, info)
    rig.send(RGB, rgb_message(rgb.data, 12.5, 41))
    (out,) = rig.labels
    assert (out.stamp, out.header.seq, out.header.frame_id) == (12.5, 41, "camera")
    assert out.classes == list(CLASSES)
    assert pixel_accuracy(out.data, truth.data) > 0.9


def test_confidence_is_published_unless_turned_off(rig, frames):
    rig.send(RGB, rgb_message(frames[1][0].data, 1.0, 0))
    conf = rig.labels[0].confidence
    assert conf.shape == frames[1][0].data.shape[:2] and conf.dtype == np.float32 and 0 < conf.min() <= conf.max() <= 1
    quiet = Rig(mode="model", backend="eager", threads=1, confidence=False)
    quiet.send(RGB, rgb_message(frames[1][0].data, 1.0, 0))
    assert quiet.labels[0].confidence is None


def test_a_frame_that_arrives_while_one_waits_replaces_it(rig, frames):
    for seq in range(3):  # three frames before the node runs: only the newest is segmented
        rig.send(RGB, rgb_message(frames[seq][0].data, float(seq), seq), drain=False)
    rig.hub.drain()
    assert [m.header.seq for m in rig.labels] == [2]


@pytest.mark.parametrize("image, reason", [
    (np.zeros((240, 320, 3), np.uint8), "blank"),
    (np.full((240, 320, 3), 255, np.uint8), "blank"),
    (np.zeros((8, 320, 3), np.uint8), "too_small"),
    (np.zeros((0, 0, 3), np.uint8), "empty"),
    (np.random.default_rng(0).integers(0, 255, (480, 640, 3), dtype=np.uint8), "size_mismatch"),
])
def test_bad_frames_are_dropped_and_counted_and_the_next_good_one_is_segmented(rig, frames, image, reason):
    rgb, _, _, info = frames[0]
    rig.send(CAMERA_INFO, info)
    rig.send(RGB, rgb_message(image, 1.0, 0))
    assert rig.labels == [] and rig.node.counters[f"dropped.{reason}"] == 1
    rig.send(RGB, rgb_message(rgb.data, 2.0, 1))
    assert [m.stamp for m in rig.labels] == [2.0]


def test_oracle_mode_forwards_the_simulators_labels(frames):
    rig = Rig(mode="oracle")
    gt = frames[0][2].model_copy(update={"header": Header(stamp=3.0, frame_id="camera", seq=7)})
    rig.send(LABELS_GT, gt)
    assert rig.labels[0].stamp == 3.0 and np.array_equal(rig.labels[0].data, gt.data)


def test_missing_weights_stop_the_node_at_start_naming_the_command(tmp_path):
    with pytest.raises(WeightsError, match="sge seg train"):
        SegmentationNode(MemoryHub().bus(), SegmentationConfig(mode="model", weights=tmp_path / "none.pt"))


def test_the_service_exits_with_a_clear_message_when_its_weights_are_missing(tmp_path):
    env = dict(os.environ, SGE_SEGMENTATION_MODE="model", SGE_SEGMENTATION_WEIGHTS=str(tmp_path / "none.pt"))
    run = subprocess.run([sys.executable, "-m", "services.segmentation", "--max-seconds", "5"], env=env,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2
    assert "cannot start" in run.stderr and "sge seg train" in run.stderr and "Traceback" not in run.stderr


def test_camera_info_of_another_size_is_not_needed_to_segment(rig, frames):
    rig.send(RGB, rgb_message(frames[0][0].data, 1.0, 0))  # no camera info yet: segmented anyway
    assert len(rig.labels) == 1
    rig.send(CAMERA_INFO, CameraInfo(width=640, height=480, fx=300, fy=300, cx=320, cy=240))
    rig.send(RGB, rgb_message(frames[0][0].data, 2.0, 1))
    assert len(rig.labels) == 1 and rig.node.counters["dropped.size_mismatch"] == 1


def test_a_config_update_that_only_a_restart_applies_is_counted_and_the_rest_applied(rig, frames):
    from schemas import ConfigUpdate
    from schemas.keys import CONFIG

    rig.driver.publish(CONFIG, ConfigUpdate(service="segmentation", values={"confidence": False}), service="segmentation")
    rig.hub.drain()
    assert rig.node.counters["config_needs_restart"] == 0
    rig.send(RGB, rgb_message(frames[0][0].data, 1.0, 0))
    assert rig.labels[-1].confidence is None  # applied at once
    rig.driver.publish(CONFIG, ConfigUpdate(service="segmentation", values={"backend": "onnx"}), service="segmentation")
    rig.hub.drain()
    assert rig.node.counters["config_needs_restart"] == 1 and rig.node.segmenter.name == "eager"
