# Mutual TLS and access control over docker-compose.yml: every service joins the router over TLS with
# its own certificate (`make certs`, deploy/tls), the router (zenoh/router-secure.json5, from `sge acl`)
# refuses a session without a certificate of the CA and lets each identity put only its own keys.
#   docker compose -f docker-compose.yml -f deploy/docker-compose.secure.yml --profile sim up -d
# Port 7448 is published on every interface for a second machine (the GPU box); plain TCP listens only
# on the router container's own loopback, so the base file's 127.0.0.1:7447 reaches nothing. Each
# container mounts the CA and its own certificate and key only (SGE_TLS_DIR: another folder of them).
# deploy/README.md, "Mutual TLS and access control".

services:
  router:
    command: ["python", "-m", "sge.router", "--config", "/etc/sge/zenoh/router-secure.json5"]
    ports: ["7448:7448"]
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/router-cert.pem:/etc/sge/tls/router-cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/router-key.pem:/etc/sge/tls/router-key.pem:ro

  sim_bridge:
    environment:
      SGE_SIM_BRIDGE_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_SIM_BRIDGE_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_SIM_BRIDGE_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_SIM_BRIDGE_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_SIM_BRIDGE_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/sim_bridge-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/sim_bridge-key.pem:/etc/sge/tls/key.pem:ro

  odometry:
    environment:
      SGE_ODOMETRY_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_ODOMETRY_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_ODOMETRY_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_ODOMETRY_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_ODOMETRY_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/odometry-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/odometry-key.pem:/etc/sge/tls/key.pem:ro

  segmentation:
    environment:
      SGE_SEGMENTATION_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_SEGMENTATION_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_SEGMENTATION_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_SEGMENTATION_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_SEGMENTATION_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/segmentation-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/segmentation-key.pem:/etc/sge/tls/key.pem:ro

  frontier:
    environment:
      SGE_FRONTIER_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_FRONTIER_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_FRONTIER_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_FRONTIER_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_FRONTIER_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/frontier-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/frontier-key.pem:/etc/sge/tls/key.pem:ro

  segmentation-gpu:
    environment:
      SGE_SEGMENTATION_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_SEGMENTATION_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_SEGMENTATION_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_SEGMENTATION_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_SEGMENTATION_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/segmentation-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/segmentation-key.pem:/etc/sge/tls/key.pem:ro

  sampler:
    environment:
      SGE_SAMPLER_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_SAMPLER_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_SAMPLER_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_SAMPLER_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_SAMPLER_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/sampler-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/sampler-key.pem:/etc/sge/tls/key.pem:ro

  validator:
    environment:
      SGE_VALIDATOR_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_VALIDATOR_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_VALIDATOR_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_VALIDATOR_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_VALIDATOR_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/validator-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/validator-key.pem:/etc/sge/tls/key.pem:ro

  planner:
    environment:
      SGE_PLANNER_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_PLANNER_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_PLANNER_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_PLANNER_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_PLANNER_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/planner-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/planner-key.pem:/etc/sge/tls/key.pem:ro

  supervisor:
    environment:
      SGE_SUPERVISOR_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_SUPERVISOR_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_SUPERVISOR_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_SUPERVISOR_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_SUPERVISOR_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/supervisor-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/supervisor-key.pem:/etc/sge/tls/key.pem:ro

  monitor:
    environment:
      SGE_MONITOR_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_MONITOR_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_MONITOR_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_MONITOR_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_MONITOR_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/monitor-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/monitor-key.pem:/etc/sge/tls/key.pem:ro

  viz:
    environment:
      SGE_VIZ_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_VIZ_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_VIZ_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_VIZ_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_VIZ_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/viz-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/viz-key.pem:/etc/sge/tls/key.pem:ro

  recorder:
    environment:
      SGE_RECORDER_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_RECORDER_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_RECORDER_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_RECORDER_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_RECORDER_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/recorder-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/recorder-key.pem:/etc/sge/tls/key.pem:ro

  ros2_bridge:
    environment:
      SGE_ROS2_BRIDGE_ZENOH__CONNECT: '["tls/router:7448"]'
      SGE_ROS2_BRIDGE_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_ROS2_BRIDGE_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/cert.pem
      SGE_ROS2_BRIDGE_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/key.pem
      SGE_ROS2_BRIDGE_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ${SGE_TLS_DIR:-./deploy/tls}/ca.pem:/etc/sge/tls/ca.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/ros2_bridge-cert.pem:/etc/sge/tls/cert.pem:ro
      - ${SGE_TLS_DIR:-./deploy/tls}/ros2_bridge-key.pem:/etc/sge/tls/key.pem:ro
