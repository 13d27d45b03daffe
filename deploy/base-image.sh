#!/usr/bin/env bash
# A base image made from Debian's packages, for a machine that reaches no image registry: Debian 12
# with its Python 3.11, in python:3.11-slim's place (BASE_IMAGE in deploy/Dockerfile).
#   bash deploy/base-image.sh [TAG]      (root; needs debootstrap and a Debian mirror: DEBIAN_MIRROR)
set -euo pipefail
tag="${1:-sge-base:bookworm}"
mirror="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
command -v debootstrap >/dev/null || { echo "base-image: debootstrap is missing (apt-get install debootstrap)" >&2; exit 2; }

root="$(mktemp -d)"
trap 'rm -rf "$root"' EXIT
echo "base-image: Debian bookworm from $mirror into $root"
debootstrap --variant=minbase --include=python3,python3-venv,ca-certificates bookworm "$root" "$mirror" >/dev/null
chroot "$root" apt-get clean
rm -rf "$root"/var/lib/apt/lists/* "$root"/var/cache/apt/*.bin
tar -C "$root" -c . | docker import --change 'ENV LANG=C.UTF-8' --change 'CMD ["python3"]' - "$tag" >/dev/null
echo "base-image: $tag ($(docker image inspect --format '{{.Size}}' "$tag" | numfmt --to=iec))"
