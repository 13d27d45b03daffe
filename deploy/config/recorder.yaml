# recorder on one machine: a Zenoh peer on loopback that joins through the router `sge launch` starts.
# Compose overrides zenoh.* (and the live view's host) with SGE_RECORDER_... environment variables.
robot: robot
zenoh:
  mode: peer
  listen: [tcp/127.0.0.1:0]
  connect: [tcp/127.0.0.1:7447]
