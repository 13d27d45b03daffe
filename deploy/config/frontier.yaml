# frontier on one machine: a Zenoh peer on loopback that joins through the router `sge launch` starts.
# Compose and the GPU box override zenoh.* with SGE_FRONTIER_ZENOH__... environment variables.
robot: robot
zenoh:
  mode: peer
  listen: [tcp/127.0.0.1:0]
  connect: [tcp/127.0.0.1:7447]
