# One image for every SGE process; the compose command picks which (docker-compose.yml).
FROM python:3.11-slim

ENV PYTHONUNBUFFERED=1 PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1
WORKDIR /opt/sge

# Sources first, configs last: editing a YAML file rebuilds one small layer.
COPY pyproject.toml ./
COPY schemas schemas
COPY sge sge
COPY services services
COPY sim_bridge sim_bridge
COPY app app
RUN pip install . && useradd --system --uid 1000 --home-dir /opt/sge sge

# The path mapping app/launch_config.py defines: deploy/config -> /etc/sge, deploy/zenoh -> /etc/sge/zenoh.
COPY deploy/config /etc/sge
COPY deploy/zenoh /etc/sge/zenoh

USER sge
EXPOSE 7447
CMD ["sge", "--help"]
