"""Run the topology natively: each service its own OS process, logs prefixed, crashes restarted.

Children are spawned (``subprocess``, never a fork of a process holding a Zenoh session) in their own
process group, so stopping one stops whatever it started. The launcher itself opens no session.
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

from app import launch_config as topo
from app import preflight
from app.launch_config import ProcessSpec
from app.services import ROUTER, SERVICES, ServiceSpec, spec
from sge.runtime import StopRequest

Sink = Callable[[str], None]


def _print_line(line: str) -> None:
    sys.stdout.write(line + "\n")
    sys.stdout.flush()


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def describe_exit(rc: int) -> str:
    if rc >= 0:
        return f"exit code {rc}"
    try:
        return f"killed by {signal.Signals(-rc).name}"
    except ValueError:
        return f"killed by signal {-rc}"


class _Child:
    """One supervised process: its current Popen, its crash history and its log reader."""

    def __init__(self, spec: ProcessSpec, sink: Sink, tail: int = 20):
        self.spec = spec
        self.sink = sink
        self.proc: subprocess.Popen | None = None
        self.reader: threading.Thread | None = None
        self.crashes: deque[float] = deque()
        self.restart_at: float | None = None
        self.state = "new"  # running, waiting (to restart), exited (cleanly), failed, stopped
        self.last_lines: deque[str] = deque(maxlen=tail)

    def spawn(self) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1", **self.spec.env}
        self.proc = subprocess.Popen(
            self.spec.argv, cwd=self.spec.cwd, env=env, stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, start_new_session=True,
        )  # fmt: skip
        self.reader = threading.Thread(target=self._read, args=(self.proc,), name=f"log-{self.spec.name}", daemon=True)
        self.reader.start()
        self.state, self.restart_at = "running", None

    def _read(self, proc: subprocess.Popen) -> None:
        for raw in iter(proc.stdout.readline, b""):
            line = raw.decode(errors="replace").rstrip("\n")
            self.last_lines.append(line)
            self.sink(f"[{self.spec.name}] {line}")
        proc.stdout.close()

    def reap(self) -> None:
        """After the leader exits: kill what is left of its group and finish reading its output."""
        _signal_group(self.proc.pid, signal.SIGKILL)
        if self.reader is not None:
            self.reader.join(timeout=2.0)


class Launcher:
    """Start, supervise and stop a set of processes. ``poll()`` restarts crashed ones with backoff.

    A crash is a non-zero exit or a death by signal; a clean exit (0) is final. More than
    ``restart_limit`` crashes of one process within ``restart_window_s`` and the launcher gives up:
    ``failed`` names that process and ``poll()`` returns False.
    """

    def __init__(
        self,
        specs: list[ProcessSpec],
        *,
        restart_limit: int = 3,
        restart_window_s: float = 60.0,
        backoff_s: float = 0.5,
        backoff_max_s: float = 10.0,
        grace_s: float = 5.0,
        sink: Sink = _print_line,
    ):
        names = [s.name for s in specs]
        if len(set(names)) != len(names):
            raise ValueError(f"duplicate process names in {names}")
        self._lock = threading.Lock()
        self.sink = self._locked(sink)
        self.children = {s.name: _Child(s, self.sink) for s in specs}
        self.restart_limit, self.restart_window_s = restart_limit, restart_window_s
        self.backoff_s, self.backoff_max_s, self.grace_s = backoff_s, backoff_max_s, grace_s
        self.failed: str | None = None

    def _locked(self, sink: Sink) -> Sink:
        def emit(line: str) -> None:
            with self._lock:
                sink(line)

        return emit

    def say(self, text: str) -> None:
        self.sink(f"[launch] {text}")

    def start(self) -> None:
        for child in self.children.values():
            self._spawn(child)
            if child.spec.ready_port is not None:
                self._wait_for_port(child)

    def _spawn(self, child: _Child) -> None:
        child.spawn()
        self.say(f"started {child.spec.name} (pid {child.proc.pid}): {' '.join(child.spec.argv)}")

    def _wait_for_port(self, child: _Child, timeout: float = 10.0) -> None:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and child.proc.poll() is None:
            with socket.socket() as s:
                s.settimeout(0.2)
                if s.connect_ex(("127.0.0.1", child.spec.ready_port)) == 0:
                    return
            time.sleep(0.05)
        self.say(f"{child.spec.name} is not accepting connections on port {child.spec.ready_port}; going on")

    def pids(self) -> dict[str, int]:
        return {n: c.proc.pid for n, c in self.children.items() if c.proc is not None and c.state == "running"}

    def poll(self) -> bool:
        """Supervise once; True while something runs or waits to restart and nothing has failed for good."""
        now = time.monotonic()
        for child in self.children.values():
            if child.state == "running" and (rc := child.proc.poll()) is not None:
                child.reap()
                self._on_exit(child, rc, now)
            elif child.state == "waiting" and now >= child.restart_at:
                self._spawn(child)
            if self.failed is not None:
                return False
        return any(c.state in ("running", "waiting") for c in self.children.values())

    def _on_exit(self, child: _Child, rc: int, now: float) -> None:
        name = child.spec.name
        if rc == 0:
            child.state = "exited"
            self.say(f"{name} exited cleanly")
            return
        child.crashes.append(now)
        while child.crashes and now - child.crashes[0] > self.restart_window_s:
            child.crashes.popleft()
        if len(child.crashes) > self.restart_limit:
            child.state, self.failed = "failed", name
            self.say(
                f"{name} failed for good ({describe_exit(rc)}; {len(child.crashes)} crashes within "
                f"{self.restart_window_s:.0f} s, restart limit {self.restart_limit})"
            )
            return
        delay = min(self.backoff_s * 2 ** (len(child.crashes) - 1), self.backoff_max_s)
        child.state, child.restart_at = "waiting", now + delay
        self.say(f"{name} crashed ({describe_exit(rc)}); restart {len(child.crashes)}/{self.restart_limit} in {delay:.1f} s")

    def stop(self) -> None:
        """SIGTERM every process group (those that stop first, then the others), wait up to the grace
        period, then SIGKILL what is left."""
        running = [c for c in self.children.values() if c.proc is not None and c.proc.poll() is None]
        deadline = time.monotonic() + self.grace_s
        for first in (True, False):
            wave = [c for c in running if c.spec.stops_first is first]
            for child in wave:
                _signal_group(child.proc.pid, signal.SIGTERM)
            for child in wave:
                self._wait_or_kill(child, deadline)
        for child in self.children.values():
            if child.proc is not None:
                child.reap()
                if child.state in ("running", "waiting"):
                    child.state = "stopped"
        if running:
            self.say("stopped " + ", ".join(c.spec.name for c in running))

    def _wait_or_kill(self, child: _Child, deadline: float) -> None:
        try:
            child.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            self.say(f"{child.spec.name} did not stop within {self.grace_s:.0f} s; killing it")
            _signal_group(child.proc.pid, signal.SIGKILL)
            child.proc.wait()

    def run(self, max_seconds: float | None = None, should_stop: Callable[[], bool] = lambda: False) -> int:
        """Start, supervise until asked to stop, time is up or a process failed for good; 1 if one did."""
        end = float("inf") if max_seconds is None else time.monotonic() + max_seconds
        self.start()
        try:
            while not should_stop() and time.monotonic() < end and self.poll():
                time.sleep(0.1)
        finally:
            self.stop()
        return 1 if self.failed else 0

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    default_dir = topo.NATIVE_CONFIG_DIR if topo.NATIVE_CONFIG_DIR.is_dir() else topo.REPO / topo.NATIVE_CONFIG_DIR
    p = preflight.Parser(prog="sge launch", description="run the SGE services as native processes")
    p.add_argument("--services", help="comma-separated names (default: every service whose entry point exists)")
    p.add_argument("--config-dir", type=Path, default=default_dir, help="where <service>.yaml files live")
    p.add_argument("--zenoh-dir", type=Path, default=default_dir.parent / topo.NATIVE_ZENOH_DIR.name)
    p.add_argument("--max-seconds", type=preflight.positive, help="stop everything after this many seconds")
    p.add_argument("--restart-limit", type=preflight.natural, default=3, help="restarts allowed per service within the window")
    p.add_argument("--restart-window", type=preflight.positive, default=60.0, help="seconds over which crashes are counted")
    p.add_argument("--router-listen", type=preflight.endpoint, default=topo.NATIVE_ROUTER_LISTEN,
                   help="where the local router listens")
    p.add_argument("--no-router", action="store_true", help="do not start a router (one runs elsewhere)")
    p.add_argument("--state", type=Path, help="the mission's state folder, to resume it (default: a new folder, "
                                              "results/launch/<UTC time>/state)")
    return p.parse_args(argv)


def state_folder(given: Path | None) -> Path:
    """The state of the services that keep some (app.services): a new mission's own folder unless one is given to resume."""
    folder = given or Path("results/launch") / datetime.now(UTC).strftime("%Y%m%dT%H%M%SZ") / "state"
    preflight.check_writable(folder, "--state")
    return folder


def chosen_services(args: argparse.Namespace) -> list[ServiceSpec]:
    """The services to start, their config files and the router's checked; ValueError: what is wrong."""
    # By default the SGE topology; a baseline (frontier) replaces part of it and is asked for by name.
    names = args.services.split(",") if args.services else [n for n, s in SERVICES.items() if s.profile != "baseline"]
    try:
        chosen = [spec(n) for n in names]
    except KeyError as e:
        raise ValueError(f"unknown service {e.args[0]!r}; known: {', '.join(SERVICES)}") from None
    if len(set(names)) != len(names):
        raise ValueError(f"--services {args.services}: a service named twice")
    chosen = [s for s in chosen if s.name != ROUTER.name]  # started anyway unless --no-router
    preflight.check_configs(chosen, args.config_dir)
    if not args.no_router:
        preflight.check_router_config(args.zenoh_dir / "router.json5", "--zenoh-dir: router config")
    return chosen


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        chosen = chosen_services(args)
        state = state_folder(args.state)
    except ValueError as e:
        print(f"sge launch: {e}", file=sys.stderr)
        return 2
    router = None if args.no_router else args.router_listen
    print(f"[launch] mission state in {state} (sge launch --state {state} resumes it)", file=sys.stderr)
    launcher = Launcher(
        topo.topology([s.name for s in chosen], args.config_dir, args.zenoh_dir, router, state.resolve()),
        restart_limit=args.restart_limit, restart_window_s=args.restart_window,
    )  # fmt: skip
    stop = StopRequest("launch")
    rc = launcher.run(args.max_seconds, should_stop=stop.is_set)
    if launcher.failed:
        tail = "\n".join(f"  {line}" for line in list(launcher.children[launcher.failed].last_lines)[-5:])
        print(f"sge launch: {launcher.failed} failed for good; stopped all services. Its last lines:\n{tail}", file=sys.stderr)
    return rc


if __name__ == "__main__":
    sys.exit(main())
