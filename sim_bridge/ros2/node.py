import itertools
import logging
from functools import partial

from rosbags.typesys import Stores, get_typestore

from schemas import NavGoal
from schemas.keys import NAV_GOAL, NAV_STATUS, ODOM, Stream
from sge.bus import Bus
from sge.node import Node
from sim_bridge.ros2.config import Ros2Config, TopicMap
from sim_bridge.ros2.convert import deserialize, point_stamped, pose_stamped
from sim_bridge.ros2.core import Command, GoalMonitor, Inputs
from sim_bridge.ros2.errors import ConversionError
from sim_bridge.ros2.rmw import SENSOR_QOS, Attachment, Graph, Publisher, RmwError, topic_key, type_hash

STORES = {"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY, "kilted": Stores.ROS2_KILTED}
POINT, POSE = "geometry_msgs/msg/PointStamped", "geometry_msgs/msg/PoseStamped"


class Ros2BridgeNode(Node):
    """A ROS 2 node as rmw_zenoh makes one, without ROS: the robot's camera, clouds and odometry in (raw
    rmw_zenoh keys, CDR), the supervisor's goals out on /way_point and Nav2's /goal_pose, the navigation
    result back; liveliness tokens put the node and its endpoints in the ROS graph."""

    name = "ros2_bridge"

    def __init__(self, bus: Bus, config: Ros2Config):
        super().__init__(bus, config)
        self.typestore = get_typestore(STORES[config.distro])
        self.inputs = Inputs(config.inputs)
        self.goals = GoalMonitor(config.goals)
        self._fixed = _fixed(config)
        self.graph = Graph(config.domain_id, bus.session_id(), config.node_name, config.namespace)
        bus.declare_token(self.graph.node_token())
        entity_ids = itertools.count(1)
        for topic in config.inputs.enabled():
            self._subscribe(topic, next(entity_ids))
        self.publishers: dict[str, Publisher] = {}
        for name, out, ros_type in (("way_point", config.goals.way_point, POINT),
                                    ("goal_pose", config.goals.goal_pose, POSE)):
            if out.enabled:
                pub = Publisher(self.graph, next(entity_ids), out.topic, ros_type, self._hash(ros_type))
                bus.declare_token(pub.token)
                self.publishers[name] = pub
        bus.subscribe(NAV_GOAL, self.on_goal)
        self.log.info("ROS 2 domain %d (%s): %s in; %s out", config.domain_id, config.distro,
                      ", ".join(f"{t.ros} -> {t.sge}" for t in config.inputs.enabled()) or "nothing",
                      ", ".join(p.key for p in self.publishers.values()) or "nothing")

    def _hash(self, ros_type: str) -> str:
        return type_hash(self.typestore, ros_type, humble=self.config.distro == "humble")

    def _subscribe(self, topic: TopicMap, eid: int) -> None:
        c, hash_ = self.config, self._hash(topic.type)
        key = topic_key(c.domain_id, topic.ros, topic.type, "*" if c.any_hash else hash_)
        self.bus.subscribe_raw(key, partial(self.on_sample, topic))
        self.bus.declare_token(self.graph.endpoint_token(eid, "MS", topic.ros, topic.type, hash_, SENSOR_QOS))

    def on_sample(self, topic: TopicMap, key: str, payload: bytes, attachment: bytes | None, _published) -> None:
        seq = 0
        try:
            seq = Attachment.decode(attachment).sequence
        except RmwError as e:
            self.count("ros2.no_attachment", "sample on %s: %s; taken anyway", key, e, level=logging.INFO)
        try:
            with self.timings.stage(topic.sge):
                sge_topic, msg = self.inputs.convert(topic, deserialize(self.typestore, payload, topic.type), seq)
        except ConversionError as e:
            self.count(f"dropped.{e.reason}", "dropped %s (%s): %s", topic.ros, topic.type, e)
            return
        self.counters[f"ros2.received.{topic.sge}"] += 1
        self.bus.publish(sge_topic, msg)
        if sge_topic is ODOM:
            for status in self.goals.on_odometry(msg):
                self.bus.publish(NAV_STATUS, status)

    def on_goal(self, goal: NavGoal) -> None:
        command, statuses = self.goals.on_goal(goal)
        if command is not None:
            self._send(command)
        for status in statuses:
            self.bus.publish(NAV_STATUS, status)

    def _send(self, command: Command) -> None:
        frame, stamp_ns = self.config.goals.frame_id, round(command.goal.stamp * 1e9)
        for name, pub in self.publishers.items():
            if name == "way_point":
                msg = point_stamped(self.typestore, command.goal, frame, command.point)
            else:
                msg = pose_stamped(self.typestore, command.goal, frame, command.yaw)
            payload = bytes(self.typestore.serialize_cdr(msg, pub.ros_type))
            self.bus.publish_raw(pub.key, payload, pub.attachment(stamp_ns), Stream.CONTROL)
            self.counters[f"ros2.published.{name}"] += 1

    def reconfigure(self, config: Ros2Config) -> None:
        """Goal settings apply now; what names keys and tokens only at the next start."""
        self.goals.settings = config.goals
        if _fixed(config) != self._fixed:
            self.counters["config_needs_restart"] += 1
            self.log.warning("topic table, domain, distro and node name apply at the next start only")


def _fixed(config: Ros2Config) -> tuple:
    return config.inputs, config.domain_id, config.distro, config.any_hash, config.node_name, config.namespace
