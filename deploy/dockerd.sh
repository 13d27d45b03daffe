#!/usr/bin/env bash
# `start`: a Docker daemon for `make test-deploy` when none answers (root; Debian's docker.io);
# `stop`: stops the one `start` started, and no other.
set -euo pipefail
pidfile="results/deploy/dockerd.pid"
case "${1:-}" in
  start)
    if docker info >/dev/null 2>&1; then exit 0; fi
    command -v dockerd >/dev/null || { echo "dockerd: no Docker daemon answers and dockerd is missing (apt-get install docker.io)" >&2; exit 2; }
    mkdir -p results/deploy
    dockerd >results/deploy/dockerd.log 2>&1 &
    echo $! >"$pidfile"
    for _ in $(seq 60); do docker info >/dev/null 2>&1 && { echo "dockerd: started (pid $(cat "$pidfile"), log results/deploy/dockerd.log)"; exit 0; }; sleep 1; done
    echo "dockerd: did not answer within 60 s (results/deploy/dockerd.log)" >&2; exit 1 ;;
  stop)
    [ -f "$pidfile" ] || exit 0
    kill "$(cat "$pidfile")" 2>/dev/null || true
    for _ in $(seq 30); do kill -0 "$(cat "$pidfile")" 2>/dev/null || break; sleep 1; done
    rm -f "$pidfile"; echo "dockerd: stopped" ;;
  *) echo "usage: deploy/dockerd.sh start|stop" >&2; exit 2 ;;
esac
