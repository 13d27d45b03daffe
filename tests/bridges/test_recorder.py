"""The recorder on the in-memory bus: every message into MCAP with its schema, Foxglove's views beside
them, read back by the mcap package and by @mcap/core (a reader nobody here wrote)."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest
from mcap.reader import make_reader

from schemas import Header, RgbImage, decode, encode
from schemas.keys import MODELS, RGB, parse_key
from services.recorder.config import RecorderConfig
from services.recorder.mcap_file import SGE_ENCODING, RecordingExists, recording_path
from services.recorder.node import RecorderNode
from sge.bus import MemoryHub
from tests.bridges.conftest import read_with_mcap_core

FOXGLOVE_CORE = {"/camera/rgb", "/segmentation/labels", "/camera/depth", "/odometry/registered_scan", "/tf",
                 "/scene/candidates", "/scene/waypoints", "/scene/plan", "/scene/goal", "/scene/explored",
                 "/scene/relocation_graph", "/odometry/pose"}


def test_every_message_is_recorded_with_its_schema(recorded):
    path, published = recorded
    counts: Counter = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != SGE_ENCODING:
                continue
            counts[channel.topic] += 1
            _, topic, _ = parse_key(channel.topic)
            assert schema.name == topic.model.SCHEMA and schema.encoding == "jsonschema"
            decode(message.data, MODELS[schema.name])  # the bytes as sent
    assert counts == published
    assert summary.statistics.chunk_count > 1 and all(c.compression == "lz4" for c in summary.chunk_indexes)


def test_the_foxglove_views_are_in_foxgloves_schemas(recorded):
    path, _ = recorded
    with open(path, "rb") as f:
        views = {c.topic: s for s, c, _ in make_reader(f).iter_messages() if c.message_encoding == "protobuf"}
    assert FOXGLOVE_CORE <= set(views)
    assert all(s.name.startswith("foxglove.") and s.encoding == "protobuf" for s in views.values())
    assert views["/camera/rgb"].name == "foxglove.RawImage"
    assert views["/scene/plan"].name == "foxglove.SceneUpdate"


def test_an_independent_reader_sees_the_same_channels_schemas_and_counts(recorded, node_clients):
    path, published = recorded
    seen = read_with_mcap_core(node_clients, path)
    assert seen["complete"]
    ours = {c["topic"]: c for c in seen["channels"] if c["messageEncoding"] == SGE_ENCODING}
    assert set(ours) == set(published)
    for key, channel in ours.items():
        assert channel["schemaName"] == parse_key(key)[1].model.SCHEMA
        assert seen["counts"][key] == published[key], key
    assert {c["topic"] for c in seen["channels"] if c["schemaEncoding"] == "protobuf"} >= FOXGLOVE_CORE


def test_a_message_that_does_not_decode_is_recorded_and_counted(tmp_path):
    hub = MemoryHub()
    node = RecorderNode(hub.bus(), RecorderConfig(output=tmp_path / "bad.mcap"))
    sender = hub.bus()
    good = encode(RgbImage(header=Header(stamp=1.0), data=np.zeros((4, 4, 3), np.uint8)))
    sender.publish_raw(RGB.key("robot"), good[:-5], stream=RGB.stream)  # cut short
    sender.publish_raw("sge/robot/some/other/key", b"not ours")
    hub.drain()
    node.close()
    with open(tmp_path / "bad.mcap", "rb") as f:
        topics = [c.topic for _, c, _ in make_reader(f).iter_messages()]
    assert topics == [RGB.key("robot"), "sge/robot/some/other/key"]  # no view for the bad frame
    assert node.counters[f"undecodable.{RGB.path}"] == 1


def test_a_recording_is_never_written_over(tmp_path):
    (tmp_path / "old.mcap").write_bytes(b"precious")
    with pytest.raises(RecordingExists, match="exists"):
        RecorderNode(MemoryHub().bus(), RecorderConfig(output=tmp_path / "old.mcap"))
    assert (tmp_path / "old.mcap").read_bytes() == b"precious"


def test_a_folder_gets_a_file_per_start_and_nothing_to_do_is_an_error(tmp_path):
    assert recording_path(tmp_path / "recordings").parent == tmp_path / "recordings"
    assert recording_path(tmp_path / "recordings").name.startswith("recording-")
    assert recording_path(tmp_path / "x.mcap") == tmp_path / "x.mcap"
    with pytest.raises(ValueError, match="nothing to do"):
        RecorderNode(MemoryHub().bus(), RecorderConfig())
