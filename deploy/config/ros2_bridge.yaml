# ROS 2 bridge on one machine: a Zenoh peer on loopback that joins through the router `sge launch` starts.
# A robot's rmw_zenoh router must be reachable from that router (docs/ros2.md); the topic table defaults
# to the CMU autonomy stack's topics. Compose overrides zenoh.* with SGE_ROS2_BRIDGE_ZENOH__... variables.
robot: robot
zenoh:
  mode: peer
  listen: [tcp/127.0.0.1:0]
  connect: [tcp/127.0.0.1:7447]
