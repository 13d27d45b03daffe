"""rmw_zenoh's key expressions, attachment and liveliness tokens, against the examples of its design
document (github.com/ros2/rmw_zenoh, docs/design.md: "Topic and Service name mapping to Zenoh key
expressions", "Graph Cache" and "Publishers"), copied here as literal strings."""

import pytest

from sim_bridge.ros2.rmw import (
    ATTACHMENT_SIZE,
    Attachment,
    Graph,
    Publisher,
    Qos,
    RmwError,
    dds_type,
    mangle,
    topic_key,
    type_hash,
)

from .rosmsgs import TS

STRING = "std_msgs/msg/String"
# design.md, "Topic and Service name mapping": the chatter topic of demo_nodes_cpp
CHATTER_HASH = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"


def test_rosbags_computes_the_documented_type_hash():
    assert type_hash(TS, STRING) == CHATTER_HASH
    assert type_hash(TS, STRING, humble=True) == "TypeHashNotSupported"


def test_topic_keys_are_the_documented_ones():
    # design.md: the chatter topic with ROS_DOMAIN_ID=0, then in the /robot1 namespace
    assert topic_key(0, "/chatter", STRING, CHATTER_HASH) == (
        "0/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18")
    assert topic_key(0, "/robot1/chatter", STRING, CHATTER_HASH) == (
        "0/robot1/chatter/std_msgs::msg::dds_::String_/RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18")
    assert topic_key(7, "/way_point", "geometry_msgs/msg/PointStamped", "TypeHashNotSupported") == (
        "7/way_point/geometry_msgs::msg::dds_::PointStamped_/TypeHashNotSupported")


@pytest.mark.parametrize("topic", ["", "/", "/a//b"])
def test_a_name_that_is_no_topic_is_refused(topic):
    with pytest.raises(RmwError):
        topic_key(0, topic, STRING, CHATTER_HASH)


def test_type_names_and_mangling():
    assert dds_type("sensor_msgs/msg/PointCloud2") == "sensor_msgs::msg::dds_::PointCloud2_"
    with pytest.raises(RmwError):
        dds_type("PointCloud2")
    assert mangle("") == "%" and mangle("/") == "%" and mangle("/robot1/chatter") == "%robot1%chatter"


def test_liveliness_tokens_are_the_documented_ones():
    # design.md, "Graph Cache": the listener node, its subscription and the talker's publisher
    listener = Graph(domain=2, zid="aac3178e146ba6f1fc6e6a4085e77f21", node="listener")
    assert listener.node_token() == "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/listener"
    assert listener.endpoint_token(10, "MS", "/chatter", STRING, CHATTER_HASH, Qos(depth=10)) == (
        "@ros2_lv/2/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MS/%/%/listener/%chatter/std_msgs::msg::dds_::String_/"
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,10:,:,:,,")
    talker = Graph(domain=2, zid="8b20917502ee955ac4476e0266340d5c", node="talker")
    assert talker.endpoint_token(10, "MP", "/chatter", STRING, CHATTER_HASH, Qos(depth=7)) == (
        "@ros2_lv/2/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/"
        "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18/::,7:,:,:,,")


def test_qos_fields_differing_from_rmw_zenohs_defaults_are_written():
    assert Qos(depth=42).keyexpr() == "::,:,:,:,,"  # every field at its default
    assert Qos(reliable=False, transient_local=True, depth=5).keyexpr() == "2:1:,5:,:,:,,"
    namespaced = Graph(domain=0, zid="ab", node="bridge", namespace="/robot1")
    assert namespaced.endpoint_token(3, "MP", "way_point", STRING, "h", Qos()).startswith(
        "@ros2_lv/0/ab/0/3/MP/%/%robot1/bridge/%way_point/")
    with pytest.raises(RmwError):
        namespaced.endpoint_token(3, "SS", "/x", STRING, "h", Qos())


def test_attachment_bytes_both_ways():
    # design.md, "Publishers": int64 LE sequence number, int64 LE source timestamp (ns), a length byte, the GID
    gid = bytes(range(16))
    raw = Attachment(5, 1_700_000_000_123_456_789, gid).encode()
    assert raw == bytes.fromhex("0500000000000000" "15cd853dfe9c9717" "10") + gid
    assert len(raw) == ATTACHMENT_SIZE == 33
    assert Attachment.decode(raw) == Attachment(5, 1_700_000_000_123_456_789, gid)


@pytest.mark.parametrize("raw", [None, b"", bytes(32), bytes(16) + b"\x08" + bytes(16)])
def test_a_malformed_attachment_is_refused(raw):
    with pytest.raises(RmwError):
        Attachment.decode(raw)


def test_a_publisher_numbers_its_samples_from_one_with_its_own_gid():
    graph = Graph(domain=0, zid="ab", node="bridge")
    pub = Publisher(graph, 1, "/way_point", "geometry_msgs/msg/PointStamped", "h")
    other = Publisher(graph, 2, "/goal_pose", "geometry_msgs/msg/PoseStamped", "h")
    first, second = Attachment.decode(pub.attachment(10)), Attachment.decode(pub.attachment(20))
    assert (first.sequence, second.sequence, second.timestamp_ns) == (1, 2, 20)
    assert first.gid == pub.gid != other.gid and len(pub.gid) == 16
    assert pub.key == "0/way_point/geometry_msgs::msg::dds_::PointStamped_/h"
