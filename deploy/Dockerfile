# One image for every SGE process; the compose command picks which (docker-compose.yml).
# Offline by design: Python packages come only from deploy/wheelhouse (`make wheelhouse` on a
# machine with PyPI), and BASE_IMAGE may be a local image made from Debian's packages
# (`make base-image`). `make image` does both when needed (deploy/README.md).
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS build
ENV PIP_NO_CACHE_DIR=1 PIP_DISABLE_PIP_VERSION_CHECK=1 PIP_NO_INDEX=1 PIP_FIND_LINKS=/wheels
RUN python3 -m venv /opt/venv
COPY deploy/wheelhouse /wheels
# Dependencies first: their layer is rebuilt only when pyproject.toml changes.
COPY pyproject.toml /src/
RUN python3 -c "import tomllib; print(*tomllib.load(open('/src/pyproject.toml', 'rb'))['project']['dependencies'], sep='\n')" \
        > /tmp/requirements.txt \
    && /opt/venv/bin/pip install -r /tmp/requirements.txt
COPY schemas /src/schemas
COPY sge /src/sge
COPY services /src/services
COPY sim_bridge /src/sim_bridge
COPY app /src/app
COPY bench /src/bench
RUN /opt/venv/bin/pip install --no-deps /src

FROM ${BASE_IMAGE}
# Everything a service writes is the sge user's: state and results (named volumes in compose), the
# compiled kernels' and matplotlib's caches.
ENV PYTHONUNBUFFERED=1 PATH=/opt/venv/bin:$PATH HOME=/var/lib/sge \
    NUMBA_CACHE_DIR=/var/cache/sge/numba MPLCONFIGDIR=/var/cache/sge/matplotlib
RUN useradd --system --uid 1000 --user-group --home-dir /var/lib/sge --no-create-home sge \
    && mkdir -p /var/lib/sge/state /var/lib/sge/results /var/cache/sge \
    && chown -R sge:sge /var/lib/sge /var/cache/sge
COPY --from=build /opt/venv /opt/venv

# The path mapping app/launch_config.py defines: deploy/config -> /etc/sge, deploy/zenoh -> /etc/sge/zenoh.
COPY deploy/config /etc/sge
COPY deploy/zenoh /etc/sge/zenoh

USER sge
WORKDIR /var/lib/sge
# Compile the numba kernels into the image, so a container's first frame and first solve are not slow.
RUN python -m app.warm
EXPOSE 7447
CMD ["sge", "--help"]
