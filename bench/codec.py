"""``sge bench codec``: a 640x480 RGB + depth frame through our codec and Zenoh, against bare Zenoh puts.

Round trips between two processes on 127.0.0.1, interleaved so both see the same machine load:
- ours: parent publishes RgbImage + DepthImage on a ZenohBus; the child, an SGE node run by the
  service runtime, decodes each, builds a new message from it and publishes it back; parent decodes.
- ours, SHM off: the same with messages put as plain bytes (``shm_threshold_bytes`` above any frame),
  so what encoding straight into Zenoh shared memory buys is measured in the same run.
- bare: the same array bytes with ``zenoh.open`` + ``declare_publisher``/``declare_subscriber``; the
  child takes each payload as bytes and puts them back; the parent takes the bytes.
Writes results/bench/codec.json. Goal: ours <= 1.2x bare at p50.
"""

from __future__ import annotations

import argparse
import json
import os
import queue
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import zenoh

from schemas import DepthImage, Header, RgbImage, decode, encode
from schemas.keys import Stream, Topic
from sge.bus.session import ZenohBus, zenoh_config
from sge.node import Node
from sge.settings import ServiceSettings, ZenohSettings, service_config

PING = {"rgb": Topic("bench/codec/ping/rgb", RgbImage, Stream.SENSOR), "depth": Topic("bench/codec/ping/depth", DepthImage, Stream.SENSOR)}
PONG = {"rgb": Topic("bench/codec/pong/rgb", RgbImage, Stream.SENSOR), "depth": Topic("bench/codec/pong/depth", DepthImage, Stream.SENSOR)}
BARE_PING, BARE_PONG = "bench/bare/ping", "bench/bare/pong"


class EchoConfig(ServiceSettings):
    model_config = service_config("codec_echo")


class EchoNode(Node):
    """Decode, rebuild, publish back: what a service that forwards a frame does."""

    name = "codec_echo"

    def __init__(self, bus, config: EchoConfig):
        super().__init__(bus, config)
        for kind, topic in PING.items():
            bus.subscribe(topic, lambda msg, kind=kind: self.bus.publish(PONG[kind], type(msg)(header=msg.header, data=msg.data)))


def bare_echo(connect: str, max_seconds: float) -> int:
    session = zenoh.open(zenoh_config(ZenohSettings(connect=[connect], listen=["tcp/127.0.0.1:0"])))
    pubs = {k: session.declare_publisher(f"{BARE_PONG}/{k}") for k in ("rgb", "depth")}
    sub = session.declare_subscriber(f"{BARE_PING}/*")
    end = time.monotonic() + max_seconds
    while time.monotonic() < end:
        sample = sub.recv()
        pubs[str(sample.key_expr).rsplit("/", 1)[1]].put(sample.payload.to_bytes())
    session.close()
    return 0


def frame(seq: int, width: int = 640, height: int = 480) -> tuple[RgbImage, DepthImage]:
    rng = np.random.default_rng(seq)
    rgb = rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8)
    depth = rng.uniform(0.1, 20.0, size=(height, width)).astype(np.float32)
    header = Header(stamp=float(seq), frame_id="camera", seq=seq)
    return RgbImage(header=header, data=rgb), DepthImage(header=header, data=depth)


NO_SHM = 1 << 40  # a threshold no message reaches


class Ours:
    def __init__(self, port: int, robot: str = "bench", shm_threshold: int | None = None):
        threshold = {} if shm_threshold is None else {"shm_threshold_bytes": shm_threshold}
        self.bus = ZenohBus(robot, ZenohSettings(listen=[f"tcp/127.0.0.1:{port}"], **threshold))
        self.got: dict[str, object] = {}
        for kind, topic in PONG.items():
            self.bus.subscribe(topic, lambda msg, kind=kind: self.got.__setitem__(kind, msg))

    def ready(self) -> bool:
        return "codec_echo" in self.bus.alive(timeout=0.5)

    def round_trip(self, rgb: RgbImage, depth: DepthImage, timeout: float = 2.0) -> float | None:
        self.got.clear()
        start = time.perf_counter()
        self.bus.publish(PING["rgb"], rgb)
        self.bus.publish(PING["depth"], depth)
        self.bus.spin(lambda: len(self.got) == 2, max_seconds=timeout)
        elapsed = time.perf_counter() - start
        ok = len(self.got) == 2 and all(m.header.seq == rgb.header.seq for m in self.got.values())
        return elapsed if ok else None


class Bare:
    def __init__(self, port: int):
        self.session = zenoh.open(zenoh_config(ZenohSettings(listen=[f"tcp/127.0.0.1:{port}"])))
        self.pubs = {k: self.session.declare_publisher(f"{BARE_PING}/{k}") for k in ("rgb", "depth")}
        self.inbox: queue.Queue[tuple[str, bytes]] = queue.Queue()
        on_sample = lambda s: self.inbox.put((str(s.key_expr).rsplit("/", 1)[1], s.payload.to_bytes()))  # noqa: E731
        self.sub = self.session.declare_subscriber(f"{BARE_PONG}/*", on_sample)

    def round_trip(self, rgb: bytes, depth: bytes, timeout: float = 2.0) -> float | None:
        start = time.perf_counter()
        self.pubs["rgb"].put(rgb)
        self.pubs["depth"].put(depth)
        got: dict[str, bytes] = {}
        try:
            while len(got) < 2:
                kind, payload = self.inbox.get(timeout=max(1e-3, start + timeout - time.perf_counter()))
                got[kind] = payload
        except queue.Empty:
            return None
        elapsed = time.perf_counter() - start
        return elapsed if len(got.get("rgb", b"")) == len(rgb) and len(got.get("depth", b"")) == len(depth) else None

    def close(self) -> None:
        self.session.close()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def codec_only(rgb: RgbImage, depth: DepthImage, n: int = 50) -> dict[str, float]:
    """Encode and decode of the frame in one process, no transport (ms, p50)."""
    enc, dec = [], []
    for _ in range(n):
        t0 = time.perf_counter()
        blobs = encode(rgb), encode(depth)
        t1 = time.perf_counter()
        decode(blobs[0], RgbImage), decode(blobs[1], DepthImage)
        enc.append(t1 - t0)
        dec.append(time.perf_counter() - t1)
    return {"encode_ms": float(np.median(enc) * 1e3), "decode_ms": float(np.median(dec) * 1e3)}


def stats(samples: list[float]) -> dict[str, float]:
    ms = np.asarray(samples) * 1e3
    p50, p95 = np.percentile(ms, [50, 95])
    return {"p50_ms": float(p50), "p95_ms": float(p95), "mean_ms": float(ms.mean()), "n": len(samples)}


def echo_env(robot: str, port: int, shm_threshold: int | None = None) -> dict[str, str]:
    env = {**os.environ, "SGE_CODEC_ECHO_ROBOT": robot, "SGE_CODEC_ECHO_ZENOH__CONNECT": json.dumps([f"tcp/127.0.0.1:{port}"]),
           "SGE_CODEC_ECHO_ZENOH__LISTEN": '["tcp/127.0.0.1:0"]', "SGE_CODEC_ECHO_LOG_LEVEL": "WARNING"}  # fmt: skip
    if shm_threshold is not None:
        env["SGE_CODEC_ECHO_ZENOH__SHM_THRESHOLD_BYTES"] = str(shm_threshold)
    return env


def children(ours_port: int, plain_port: int, bare_port: int, max_seconds: float) -> list[subprocess.Popen]:
    node = [sys.executable, "-m", "bench.codec", "--echo-node", "--max-seconds", str(max_seconds)]
    bare = [sys.executable, "-m", "bench.codec", "--bare-echo", f"tcp/127.0.0.1:{bare_port}", "--max-seconds", str(max_seconds)]
    runs = ((node, echo_env("bench", ours_port)), (node, echo_env("bench_plain", plain_port, NO_SHM)), (bare, dict(os.environ)))
    return [subprocess.Popen(argv, env=env, start_new_session=True) for argv, env in runs]


def wait_ready(ours: list[Ours], bare: Bare, rgb: RgbImage, depth: DepthImage, timeout: float = 60.0) -> None:
    deadline = time.monotonic() + timeout
    for path in ours:
        while not path.ready() or path.round_trip(rgb, depth, 0.5) is None:
            if time.monotonic() > deadline:
                raise RuntimeError("the codec echo node did not answer")
    while bare.round_trip(rgb.data.tobytes(), depth.data.tobytes(), 0.5) is None:
        if time.monotonic() > deadline:
            raise RuntimeError("the bare echo did not answer")


def measure(n: int, warmup: int) -> dict:
    ours_port, plain_port, bare_port = free_port(), free_port(), free_port()
    procs = children(ours_port, plain_port, bare_port, max_seconds=600)
    ours = plain = bare = None
    try:
        ours, plain, bare = Ours(ours_port), Ours(plain_port, "bench_plain", NO_SHM), Bare(bare_port)
        frames = [frame(seq) for seq in range(8)]
        wait_ready([ours, plain], bare, *frames[0])
        samples: dict[str, list[float]] = {"ours": [], "ours_plain": [], "bare": []}
        lost = {name: 0 for name in samples}
        for i in range(warmup + n):
            rgb, depth = frames[i % len(frames)]
            rgb = rgb.model_copy(update={"header": Header(stamp=float(i), frame_id="camera", seq=i)})
            depth = depth.model_copy(update={"header": rgb.header})
            rgb_bytes, depth_bytes = rgb.data.tobytes(), depth.data.tobytes()
            timed = (("ours", ours.round_trip(rgb, depth)), ("ours_plain", plain.round_trip(rgb, depth)), ("bare", bare.round_trip(rgb_bytes, depth_bytes)))
            for name, dt in timed:
                if dt is None:
                    lost[name] += 1
                elif i >= warmup:
                    samples[name].append(dt)
        result = {name: {**stats(v), "lost": lost[name]} for name, v in samples.items()}
        result["codec_only"] = codec_only(*frames[0])
        result["payload_bytes"] = int(frames[0][0].data.nbytes + frames[0][1].data.nbytes)
        result["load_average"] = os.getloadavg()[0]
        result["cpus"] = os.cpu_count()
        return result
    finally:
        for path in (ours, plain):
            if path is not None:
                path.bus.close()
        if bare is not None:
            bare.close()
        for proc in procs:
            proc.terminate()
            proc.wait(timeout=10)


def report(result: dict, out: Path) -> None:
    ratio50 = result["ours"]["p50_ms"] / result["bare"]["p50_ms"]
    ratio95 = result["ours"]["p95_ms"] / result["bare"]["p95_ms"]
    result.update(ratio_p50=ratio50, ratio_p95=ratio95, goal_ratio_p50=1.2, goal_met=ratio50 <= 1.2)
    print(f"640x480 RGB (uint8) + depth (float32), {result['payload_bytes'] / 1e6:.2f} MB per round trip leg, "
          f"two processes on 127.0.0.1 (load average {result['load_average']:.1f} on {result['cpus']} CPUs)")  # fmt: skip
    print(f"{'path':<26}{'p50 ms':>9}{'p95 ms':>9}{'mean ms':>9}{'n':>6}{'lost':>6}")
    for name, label in (("ours", "ours (codec + ZenohBus)"), ("ours_plain", "ours, SHM off"), ("bare", "bare zenoh put")):
        r = result[name]
        print(f"{label:<26}{r['p50_ms']:>9.3f}{r['p95_ms']:>9.3f}{r['mean_ms']:>9.3f}{r['n']:>6}{r['lost']:>6}")
    print(f"{'ratio ours / bare':<26}{ratio50:>9.2f}{ratio95:>9.2f}   goal p50 <= 1.2: {'met' if ratio50 <= 1.2 else 'NOT met'}")
    plain50 = result["ours_plain"]["p50_ms"] / result["bare"]["p50_ms"]
    plain95 = result["ours_plain"]["p95_ms"] / result["bare"]["p95_ms"]
    result.update(ratio_plain_p50=plain50, ratio_plain_p95=plain95)
    print(f"{'ratio SHM off / bare':<26}{plain50:>9.2f}{plain95:>9.2f}")
    c = result["codec_only"]
    print(f"codec alone, one process: encode {c['encode_ms']:.3f} ms, decode {c['decode_ms']:.3f} ms (p50, both images)")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2))
    print(f"wrote {out}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sge bench codec", description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=300, help="measured round trips per path")
    p.add_argument("--warmup", type=int, default=20)
    p.add_argument("--out", type=Path, default=Path("results/bench/codec.json"))
    p.add_argument("--echo-node", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--bare-echo", metavar="ENDPOINT", help=argparse.SUPPRESS)
    p.add_argument("--max-seconds", type=float, default=600.0, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.echo_node:
        from sge.runtime import main as run_service

        return run_service("codec_echo", EchoConfig, EchoNode, ["--max-seconds", str(args.max_seconds)])
    if args.bare_echo:
        return bare_echo(args.bare_echo, args.max_seconds)
    report(measure(args.n, args.warmup), args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
