#!/usr/bin/env bash
# Build sge:latest with no image registry and no index: the base image is pulled when a registry
# answers, else made from Debian's packages (deploy/base-image.sh); Python packages come from the
# wheelhouse (`make wheelhouse` makes it where PyPI is reachable; copy it to an air-gapped robot).
#   bash deploy/image.sh [BASE_IMAGE]      (default python:3.11-slim, else sge-base:bookworm)
set -euo pipefail
base="${1:-python:3.11-slim}"
local_base="sge-base:bookworm"
ls deploy/wheelhouse/torch-*.whl >/dev/null 2>&1 || { echo "image: deploy/wheelhouse is empty: run make wheelhouse first" >&2; exit 2; }
if ! docker image inspect "$base" >/dev/null 2>&1 && ! timeout 60 docker pull -q "$base" >/dev/null 2>&1; then
  echo "image: $base cannot be pulled; using $local_base from Debian's packages"
  base="$local_base"
  docker image inspect "$base" >/dev/null 2>&1 || bash deploy/base-image.sh "$base"
fi
docker build --build-arg BASE_IMAGE="$base" -f deploy/Dockerfile -t sge:latest .
echo "image: sge:latest on $base ($(docker image inspect --format '{{.Size}}' sge:latest | numfmt --to=iec))"
