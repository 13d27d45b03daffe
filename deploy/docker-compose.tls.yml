# The robot's router with a mutual-TLS listener for the GPU box (deploy/README.md, "The GPU box over TLS"),
# over docker-compose.yml:
#   docker compose -f docker-compose.yml -f deploy/docker-compose.tls.yml up -d --scale segmentation=0
# The certificates (`make certs`) are in deploy/tls, readable by uid 1000 (the image's user).
services:
  router:
    command: ["python", "-m", "sge.router", "--config", "/etc/sge/zenoh/router-tls.json5"]
    ports: ["7448:7448"]  # on every interface: the GPU box is another machine; only a CA-signed client gets in
    volumes:
      - ./deploy/tls:/etc/sge/tls:ro
