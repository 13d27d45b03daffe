# The GPU box: segmentation alone (the trained model on CUDA), a Zenoh client of the robot's router
# over mutual TLS, with the segmentation identity's certificate (the robot: docker-compose.secure.yml).
#   SGE_ROBOT_ROUTER=tls/192.168.1.10:7448 docker compose -f deploy/docker-compose.gpu.yml up
# Certificates are not committed: `make certs` writes ca.pem, segmentation-cert.pem and
# segmentation-key.pem to deploy/tls/ (deploy/README.md). Works with `docker compose` and
# docker-compose 1.29; the project name is this folder's, or COMPOSE_PROJECT_NAME.

services:
  segmentation:
    image: sge-cuda:latest
    build: { context: .., dockerfile: deploy/Dockerfile.cuda }
    restart: unless-stopped
    init: true
    command: ["python", "-m", "services.segmentation", "--config", "/etc/sge/segmentation.yaml"]
    labels: { sge.service: segmentation }
    environment:
      SGE_SEGMENTATION_MODE: model
      SGE_SEGMENTATION_DEVICE: cuda
      SGE_SEGMENTATION_ZENOH__CONFIG_FILE: /etc/sge/zenoh/gpu-client.json5
      SGE_SEGMENTATION_ZENOH__MODE: client
      SGE_SEGMENTATION_ZENOH__CONNECT: '["${SGE_ROBOT_ROUTER:-tls/robot.local:7448}"]'
      SGE_SEGMENTATION_ZENOH__LISTEN: "[]"
      SGE_SEGMENTATION_ZENOH__TLS__ROOT_CA_CERTIFICATE: /etc/sge/tls/ca.pem
      SGE_SEGMENTATION_ZENOH__TLS__CERTIFICATE: /etc/sge/tls/segmentation-cert.pem
      SGE_SEGMENTATION_ZENOH__TLS__PRIVATE_KEY: /etc/sge/tls/segmentation-key.pem
      SGE_SEGMENTATION_ZENOH__TLS__ENABLE_MTLS: "true"
    volumes:
      - ./tls:/etc/sge/tls:ro
    healthcheck:
      test: ["CMD", "python", "-m", "sge.health", "segmentation", "--config", "/etc/sge/segmentation.yaml"]
      interval: 10s
      timeout: 30s
      retries: 3
      start_period: 60s
    deploy:
      resources:
        reservations:
          devices:
            - driver: nvidia
              count: 1
              capabilities: [gpu]
