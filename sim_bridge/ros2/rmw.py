"""rmw_zenoh's wire conventions, as its design document (ros2/rmw_zenoh, docs/design.md) states them:
topic key expressions, the attachment of every sample, and the liveliness tokens of the ROS graph.

Pure strings and bytes: no transport here.
"""

from __future__ import annotations

import hashlib
import struct
from dataclasses import dataclass

ADMIN_SPACE = "@ros2_lv"  # a hermetic chunk: `*` and `**` never match it
HASH_NOT_SUPPORTED = "TypeHashNotSupported"  # Humble has no type hashes; rmw_zenoh writes this in their place
GID_LENGTH = 16
ATTACHMENT = struct.Struct("<qqB")  # sequence number, source timestamp (ns since the epoch), GID length
ATTACHMENT_SIZE = ATTACHMENT.size + GID_LENGTH  # 33
DEFAULT_DEPTH = 42  # rmw_zenoh's history depth when none is given: left out of a QoS key


class RmwError(ValueError):
    """A sample or name that does not follow rmw_zenoh's format."""


def dds_type(ros_type: str) -> str:
    """``sensor_msgs/msg/Image`` -> ``sensor_msgs::msg::dds_::Image_`` (the type name as DDS declares it)."""
    parts = ros_type.split("/")
    if len(parts) != 3 or not all(parts):
        raise RmwError(f"type {ros_type!r} is not <package>/msg/<Name>")
    pkg, kind, name = parts
    return f"{pkg}::{kind}::dds_::{name}_"


def type_hash(typestore, ros_type: str, humble: bool = False) -> str:
    """``RIHS01_<sha256>`` of the type's description (REP-2016), or Humble's placeholder."""
    return HASH_NOT_SUPPORTED if humble else typestore.hash_rihs01(ros_type)


def topic_key(domain: int, topic: str, ros_type: str, hash_: str) -> str:
    """``<domain>/<fully qualified name, no leading slash>/<dds type>/<hash>``."""
    name = topic.strip("/")
    if not name or "//" in name:
        raise RmwError(f"topic {topic!r} is not a fully qualified ROS name")
    return f"{domain}/{name}/{dds_type(ros_type)}/{hash_}"


def mangle(name: str) -> str:
    """Each ``/`` as ``%``; an empty name (the root namespace, no enclave) is ``%``."""
    return name.replace("/", "%") or "%"


@dataclass(frozen=True)
class Qos:
    """The few QoS fields the bridge sets; rmw_zenoh writes each field only where it differs from its
    default (reliable, volatile, keep last 42, infinite deadline, lifespan and lease, automatic)."""

    reliable: bool = True
    transient_local: bool = False
    depth: int = 10

    def keyexpr(self) -> str:
        reliability = "" if self.reliable else "2"  # RMW_QOS_POLICY_RELIABILITY_BEST_EFFORT
        durability = "1" if self.transient_local else ""  # RMW_QOS_POLICY_DURABILITY_TRANSIENT_LOCAL
        depth = "" if self.depth == DEFAULT_DEPTH else str(self.depth)
        # reliability:durability:history,depth:deadline s,ns:lifespan s,ns:liveliness,lease s,ns
        return f"{reliability}:{durability}:,{depth}:,:,:,,"


SENSOR_QOS = Qos(reliable=False, depth=5)  # rclcpp's SensorDataQoS
COMMAND_QOS = Qos()  # rclcpp's default: reliable, volatile, depth 10


@dataclass(frozen=True)
class Graph:
    """Where the bridge's node sits in the ROS graph: its tokens are built from this."""

    domain: int
    zid: str  # the Zenoh session id, hex
    node: str
    namespace: str = ""
    enclave: str = ""
    nid: int = 0

    def _prefix(self, eid: int, kind: str) -> str:
        return (f"{ADMIN_SPACE}/{self.domain}/{self.zid}/{self.nid}/{eid}/{kind}/{mangle(self.enclave)}/"
                f"{mangle(self.namespace)}/{mangle(self.node)}")

    def node_token(self) -> str:
        """The node's own token: its entity id is its node id."""
        return self._prefix(self.nid, "NN")

    def endpoint_token(self, eid: int, kind: str, topic: str, ros_type: str, hash_: str, qos: Qos) -> str:
        """A publisher (``MP``) or subscription (``MS``) of this node."""
        if kind not in ("MP", "MS"):
            raise RmwError(f"endpoint kind {kind!r} is not MP or MS")
        qualified = topic if topic.startswith("/") else "/" + topic
        return f"{self._prefix(eid, kind)}/{mangle(qualified)}/{dds_type(ros_type)}/{hash_}/{qos.keyexpr()}"


def gid_for(token: str) -> bytes:
    """A 16-byte id unique to an entity, stable for its token (rmw_zenoh hashes the token too; receivers
    only compare GIDs, so the hash function need not be the same)."""
    return hashlib.blake2b(token.encode(), digest_size=GID_LENGTH).digest()


@dataclass(frozen=True)
class Attachment:
    sequence: int
    timestamp_ns: int
    gid: bytes

    def encode(self) -> bytes:
        if len(self.gid) != GID_LENGTH:
            raise RmwError(f"a GID has {GID_LENGTH} bytes, got {len(self.gid)}")
        return ATTACHMENT.pack(self.sequence, self.timestamp_ns, GID_LENGTH) + self.gid

    @classmethod
    def decode(cls, data: bytes | None) -> Attachment:
        if data is None:
            raise RmwError("no attachment (rmw_zenoh sends one with every sample)")
        if len(data) != ATTACHMENT_SIZE:
            raise RmwError(f"attachment has {len(data)} bytes, rmw_zenoh's has {ATTACHMENT_SIZE}")
        sequence, stamp, length = ATTACHMENT.unpack_from(data)
        if length != GID_LENGTH:
            raise RmwError(f"attachment GID length byte is {length}, not {GID_LENGTH}")
        return cls(sequence, stamp, bytes(data[ATTACHMENT.size:]))


class Publisher:
    """One ROS publisher's state: its key, token, GID and the sequence numbers of its samples."""

    def __init__(self, graph: Graph, eid: int, topic: str, ros_type: str, hash_: str, qos: Qos = COMMAND_QOS):
        self.key = topic_key(graph.domain, topic, ros_type, hash_)
        self.token = graph.endpoint_token(eid, "MP", topic, ros_type, hash_, qos)
        self.gid = gid_for(self.token)
        self.ros_type = ros_type
        self.sequence = 0

    def attachment(self, timestamp_ns: int) -> bytes:
        self.sequence += 1
        return Attachment(self.sequence, timestamp_ns, self.gid).encode()
