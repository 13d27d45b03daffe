"""Foxglove views of SGE messages (read back through Foxglove's own protobuf schemas), and the key parser
the recorder and replay name channels by."""

from __future__ import annotations

import base64
from collections import Counter

import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory
from mcap.reader import make_reader

from schemas import CameraInfo, ExploredUpdate, Header, LabelImage, Odometry, TabooList, encode
from schemas.classes import PALETTE
from schemas.geometry import Pose
from schemas.keys import EXPLORED, LABELS, ODOM, TABOO, TOPICS, parse_key
from services.recorder.core import Recorder
from services.recorder.mcap_file import McapFile
from services.recorder.views import UNKNOWN_CLASS, FoxgloveViews, label_colours


def read(view) -> dict:
    """The view's bytes parsed with the schema it is written under (a FileDescriptorSet), as a dict."""
    schema = type(view).get_schema()
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(bytes(schema.data)).file:
        pool.Add(file)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return json_format.MessageToDict(cls.FromString(view.encode()), preserving_proto_field_name=True)


@pytest.mark.parametrize("topic", TOPICS, ids=[t.path for t in TOPICS])
def test_every_topic_key_parses_back_to_its_topic(topic):
    service = "sampler" if topic.per_service else None
    assert parse_key(topic.key("r2", service)) == ("r2", topic, service)


@pytest.mark.parametrize("key", ["sge/robot", "sge/robot/nope", "ros/robot/camera/rgb", "sge/robot/diagnostics",
                                 "sge/robot/camera/rgb/extra"])
def test_a_key_no_topic_owns_parses_to_none(key):
    assert parse_key(key) is None


def test_labels_are_drawn_in_the_palette_of_their_own_class_table():
    lut = label_colours(("grass", "mystery", "sign"))
    assert tuple(lut[0]) == PALETTE["grass"] and tuple(lut[2]) == PALETTE["sign"]
    assert tuple(lut[1]) == UNKNOWN_CLASS and tuple(lut[200]) == UNKNOWN_CLASS
    msg = LabelImage(header=Header(stamp=2.5, frame_id="camera"), data=np.array([[0, 2]], np.uint8),
                     classes=["grass", "mystery", "sign"])
    [(channel, view)] = FoxgloveViews().convert(LABELS, msg)
    image = read(view)
    assert channel == "/segmentation/labels" and type(view).get_schema().name == "foxglove.RawImage"
    assert image["encoding"] == "rgb8" and (image["width"], image["height"], image["step"]) == (2, 1, 6)
    assert base64.b64decode(image["data"]) == bytes(PALETTE["grass"] + PALETTE["sign"])
    assert image["frame_id"] == "camera" and image["timestamp"] == "1970-01-01T00:00:02.500Z"


def test_explored_batches_accumulate_and_the_whole_set_replaces_them():
    views = FoxgloveViews()
    batch = ExploredUpdate(header=Header(stamp=1.0), voxel_size=0.5, voxels=np.array([[0, 0, 0], [2, 0, 1]], np.int32))
    [(_, first)], [(_, second)] = views.convert(EXPLORED, batch), views.convert(EXPLORED, batch)
    first, second = read(first), read(second)
    assert [e["id"] for e in first["entities"]] == ["explored/1"] and [e["id"] for e in second["entities"]] == ["explored/2"]
    assert "deletions" not in first
    cube = first["entities"][0]["cubes"][1]
    assert (cube["pose"]["position"]["x"], cube["pose"]["position"]["z"], cube["size"]["x"]) == (1.25, 0.75, 0.5)
    [(_, update)] = views.convert(EXPLORED, batch.model_copy(update={"full": True}))
    update = read(update)
    assert update["deletions"][0]["type"] == "ALL" and len(update["entities"][0]["cubes"]) == 2


def test_each_taboo_cube_has_its_own_size():
    msg = TabooList(header=Header(stamp=1.0), centres=np.array([[1.0, 2.0, 0.0], [-3.0, 0.5, 1.0]]),
                    half_sizes=np.array([0.5, 2.0]), expires=np.array([10.0, 20.0]))
    [(channel, view)] = FoxgloveViews().convert(TABOO, msg)
    cubes = read(view)["entities"][0]["cubes"]
    assert channel == "/scene/taboo" and [c["size"]["y"] for c in cubes] == [1.0, 4.0]
    assert [(c["pose"]["position"]["x"], c["pose"]["position"]["y"]) for c in cubes] == [(1.0, 2.0), (-3.0, 0.5)]


def test_the_calibration_that_never_changes_is_viewed_at_the_view_rate_like_the_images(tmp_path):
    file = McapFile(tmp_path / "info.mcap")
    recorder = Recorder(file, None, foxglove=True, view_rate_hz=1.0, count=lambda *a: None)
    info = CameraInfo(header=Header(stamp=0.0, frame_id="camera"), width=4, height=3, fx=2.0, fy=2.0, cx=2.0, cy=1.5)
    for i in range(10):  # 5 Hz for 2 s of log time
        recorder.add("sge/robot/camera/info", encode(info), log_time_ns=i * 200_000_000)
    file.close()
    with open(file.path, "rb") as f:
        counts = Counter(channel.topic for _, channel, _ in make_reader(f).iter_messages())
    assert counts["sge/robot/camera/info"] == 10 and counts["/camera/calibration"] == 2


def test_odometry_in_its_own_frame_is_joined_to_the_services_world():
    odom = Odometry(header=Header(stamp=3.0, frame_id="odom"), pose=Pose.planar(1.0, 2.0, 0.0, 0.3))
    def frames(msg):
        return {(t["parent_frame_id"], t["child_frame_id"]) for c, v in FoxgloveViews().convert(ODOM, msg)
                if c == "/tf" for t in [read(v)]}

    assert frames(odom) == {("odom", "base_link"), ("odom", "world")}
    assert frames(odom.model_copy(update={"header": Header(stamp=3.0, frame_id="world")})) == {("world", "base_link")}
