# The SGE topology in containers: one image, one compose service per process, a Zenoh router.
# Services are Zenoh clients of the router (SGE_<SERVICE>_ZENOH__* below override deploy/config/*.yaml).
# Commands match `sge launch` (app/launch_config.py); tests/foundation/test_compose.py fails when they drift.
# Works with the `docker compose` plugin and Debian's docker-compose 1.29 (COMPOSE=docker-compose make ...);
# the project name is the folder's, or COMPOSE_PROJECT_NAME. Build the image first: `make image`.
#   docker compose up                        core services + router
#   docker compose --profile sim up          + the simulator
#   docker compose --profile viz up          + the Foxglove live view (ws://127.0.0.1:8765) and the progress monitor
#   docker compose --profile record up       + the recorder (MCAP files on the results volume, recordings/)
#   docker compose --profile ros2 up --scale sim_bridge=0 --scale odometry=0   a ROS 2 robot over rmw_zenoh
#   docker compose --profile gpu up --scale segmentation=0   segmentation on the GPU instead

x-sge: &sge
  image: sge:latest
  build:
    context: .
    dockerfile: deploy/Dockerfile
    args: { BASE_IMAGE: "${SGE_BASE_IMAGE:-python:3.11-slim}" }
  restart: unless-stopped
  init: true  # configs are in the image: deploy/config -> /etc/sge, deploy/zenoh -> /etc/sge/zenoh
  volumes:  # kept across `down` / `up`; `down -v` starts the next mission afresh
    - state:/var/lib/sge/state
    - results:/var/lib/sge/results

x-behind-router: &behind-router
  depends_on:
    router: { condition: service_healthy }

# A check starts a Python process that joins the bus: on a loaded 2-core machine it may take seconds.
x-health: &health
  interval: 10s
  timeout: 30s
  retries: 3
  start_period: 60s

services:
  router:
    <<: *sge
    command: ["python", "-m", "sge.router", "--config", "/etc/sge/zenoh/router.json5"]
    labels: { sge.service: router }
    ports: ["127.0.0.1:7447:7447"]  # this machine only; the GPU box joins over TLS (deploy/README.md)
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "router", "--connect", "tcp/127.0.0.1:7447"]

  sim_bridge:
    <<: [*sge, *behind-router]
    profiles: [sim]
    command: ["python", "-m", "sim_bridge", "--config", "/etc/sge/sim_bridge.yaml"]
    labels: { sge.service: sim_bridge }
    environment:
      SGE_SIM_BRIDGE_ZENOH__MODE: client
      SGE_SIM_BRIDGE_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_SIM_BRIDGE_ZENOH__LISTEN: "[]"
      SGE_SIM_BRIDGE_STATE_DIR: /var/lib/sge/state/sim_bridge
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "sim_bridge", "--config", "/etc/sge/sim_bridge.yaml"]

  odometry:
    <<: [*sge, *behind-router]
    command: ["python", "-m", "services.odometry", "--config", "/etc/sge/odometry.yaml"]
    labels: { sge.service: odometry }
    environment:
      SGE_ODOMETRY_ZENOH__MODE: client
      SGE_ODOMETRY_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_ODOMETRY_ZENOH__LISTEN: "[]"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "odometry", "--config", "/etc/sge/odometry.yaml"]

  segmentation:
    <<: [*sge, *behind-router]
    command: ["python", "-m", "services.segmentation", "--config", "/etc/sge/segmentation.yaml"]
    labels: { sge.service: segmentation }
    environment:
      SGE_SEGMENTATION_ZENOH__MODE: client
      SGE_SEGMENTATION_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_SEGMENTATION_ZENOH__LISTEN: "[]"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "segmentation", "--config", "/etc/sge/segmentation.yaml"]

  frontier:
    <<: [*sge, *behind-router]
    profiles: [baseline]
    command: ["python", "-m", "services.frontier", "--config", "/etc/sge/frontier.yaml"]
    labels: { sge.service: frontier }
    environment:
      SGE_FRONTIER_ZENOH__MODE: client
      SGE_FRONTIER_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_FRONTIER_ZENOH__LISTEN: "[]"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "frontier", "--config", "/etc/sge/frontier.yaml"]

  segmentation-gpu:
    <<: [*sge, *behind-router]
    profiles: [gpu]
    command: ["python", "-m", "services.segmentation", "--config", "/etc/sge/segmentation.yaml"]
    labels: { sge.service: segmentation }
    environment:
      SGE_SEGMENTATION_ZENOH__MODE: client
      SGE_SEGMENTATION_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_SEGMENTATION_ZENOH__LISTEN: "[]"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "segmentation", "--config", "/etc/sge/segmentation.yaml"]
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]

  sampler:
    <<: [*sge, *behind-router]
    command: ["python", "-m", "services.sampler", "--config", "/etc/sge/sampler.yaml"]
    labels: { sge.service: sampler }
    environment:
      SGE_SAMPLER_ZENOH__MODE: client
      SGE_SAMPLER_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_SAMPLER_ZENOH__LISTEN: "[]"
      SGE_SAMPLER_STATE_DIR: /var/lib/sge/state/sampler
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "sampler", "--config", "/etc/sge/sampler.yaml"]

  validator:
    <<: [*sge, *behind-router]
    command: ["python", "-m", "services.validator", "--config", "/etc/sge/validator.yaml"]
    labels: { sge.service: validator }
    environment:
      SGE_VALIDATOR_ZENOH__MODE: client
      SGE_VALIDATOR_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_VALIDATOR_ZENOH__LISTEN: "[]"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "validator", "--config", "/etc/sge/validator.yaml"]

  planner:
    <<: [*sge, *behind-router]
    command: ["python", "-m", "services.planner", "--config", "/etc/sge/planner.yaml"]
    labels: { sge.service: planner }
    environment:
      SGE_PLANNER_ZENOH__MODE: client
      SGE_PLANNER_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_PLANNER_ZENOH__LISTEN: "[]"
      SGE_PLANNER_STATE_DIR: /var/lib/sge/state/planner
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "planner", "--config", "/etc/sge/planner.yaml"]

  supervisor:
    <<: [*sge, *behind-router]
    command: ["python", "-m", "services.supervisor", "--config", "/etc/sge/supervisor.yaml"]
    labels: { sge.service: supervisor }
    environment:
      SGE_SUPERVISOR_ZENOH__MODE: client
      SGE_SUPERVISOR_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_SUPERVISOR_ZENOH__LISTEN: "[]"
      SGE_SUPERVISOR_STATE_DIR: /var/lib/sge/state/supervisor
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "supervisor", "--config", "/etc/sge/supervisor.yaml"]

  monitor:
    <<: [*sge, *behind-router]
    profiles: [viz]
    command: ["python", "-m", "sge.monitor", "--config", "/etc/sge/monitor.yaml"]
    labels: { sge.service: monitor }
    environment:
      SGE_MONITOR_ZENOH__MODE: client
      SGE_MONITOR_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_MONITOR_ZENOH__LISTEN: "[]"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "monitor", "--config", "/etc/sge/monitor.yaml"]

  viz:
    <<: [*sge, *behind-router]
    profiles: [viz]
    command: ["python", "-m", "services.recorder.viz", "--config", "/etc/sge/viz.yaml"]
    labels: { sge.service: viz }
    ports: ["127.0.0.1:8765:8765"]  # Foxglove app: open connection, ws://localhost:8765
    environment:
      SGE_VIZ_ZENOH__MODE: client
      SGE_VIZ_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_VIZ_ZENOH__LISTEN: "[]"
      SGE_VIZ_LIVE_HOST: 0.0.0.0  # inside the container; the port is published on the host's loopback only
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "viz", "--config", "/etc/sge/viz.yaml"]

  recorder:
    <<: [*sge, *behind-router]
    profiles: [record]
    command: ["python", "-m", "services.recorder", "--config", "/etc/sge/recorder.yaml"]
    labels: { sge.service: recorder }
    environment:
      SGE_RECORDER_ZENOH__MODE: client
      SGE_RECORDER_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_RECORDER_ZENOH__LISTEN: "[]"
      SGE_RECORDER_OUTPUT: /var/lib/sge/results/recordings/  # a folder: one file per start, named by its UTC time
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "recorder", "--config", "/etc/sge/recorder.yaml"]

  ros2_bridge:
    <<: [*sge, *behind-router]
    profiles: [ros2]
    command: ["python", "-m", "sim_bridge.ros2", "--config", "/etc/sge/ros2_bridge.yaml"]
    labels: { sge.service: ros2_bridge }
    environment:
      SGE_ROS2_BRIDGE_ZENOH__MODE: client
      SGE_ROS2_BRIDGE_ZENOH__CONNECT: '["tcp/router:7447"]'
      SGE_ROS2_BRIDGE_ZENOH__LISTEN: "[]"
    healthcheck:
      <<: *health
      test: ["CMD", "python", "-m", "sge.health", "ros2_bridge", "--config", "/etc/sge/ros2_bridge.yaml"]

volumes:
  state:
  results:
