# segmentation on one machine: a Zenoh peer on loopback that joins through the router `sge launch` starts.
# Compose and the GPU box override zenoh.* with SGE_SEGMENTATION_ZENOH__... environment variables.
robot: robot
zenoh:
  mode: peer
  listen: [tcp/127.0.0.1:0]
  connect: [tcp/127.0.0.1:7447]
# oracle: the simulator's labels; model: the trained network on the camera's RGB (weights, device,
# backend and the rest: services/segmentation/config.py; README, "Segmentation").
mode: oracle
