# frontier on one machine: a Zenoh peer on loopback that joins through the router `sge launch` starts.
# Compose and the GPU box override zenoh.* with SGE_FRONTIER_ZENOH__... environment variables.
robot: robot
zenoh:
  mode: peer
  listen: [tcp/127.0.0.1:0]
  connect: [tcp/127.0.0.1:7447]
# nearest: the nearest frontier (explore_lite); next_best_view: the view that sees most unseen volume
# for its travel (NBVP, TARE's local planner; `sge run --planner nbv`)
strategy: nearest
