"""``sge bench seg``: ms per frame of the segmentation network, the plain eager pass against the service's paths.

Every path includes its pre- and post-processing (uint8 RGB in, uint8 labels out), batch 1. ``eager`` is
the textbook pass (``no_grad``, NCHW float input, ``argmax`` of the logits); ``service-eager`` is what
the service runs on PyTorch (inference mode, channels-last, labels and confidence in the graph);
``service-onnx`` the same graph in ONNX Runtime. Paths alternate frame by frame, so machine noise falls
on all alike; ``agree`` is the share of pixels with the eager pass's label. Frames are the simulator's.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np
import torch
from rich.console import Console
from rich.table import Table

from schemas.classes import CLASSES
from services.segmentation import weights
from services.segmentation.config import DEFAULT_WEIGHTS
from services.segmentation.inference import Eager, OnnxRuntime, Result, pick_device


class PlainEager:
    def __init__(self, net: torch.nn.Module, device: torch.device):
        self.net, self.device = net.to(device).eval(), device

    def __call__(self, rgb: np.ndarray) -> Result:
        x = torch.from_numpy(rgb.transpose(2, 0, 1).astype(np.float32) / 255.0)[None].to(self.device)
        with torch.no_grad():
            labels = self.net(x)[0].argmax(0).to(torch.uint8).cpu().numpy()
        return Result(labels, np.empty(0, np.float32))


def frames_for(size: tuple[int, int], n: int) -> list[np.ndarray]:
    from sim_bridge.dataset import render_frames
    from sim_bridge.worlds import make_world

    worlds = ("campus", "mine", "forest_trail", "indoor")
    per = max(1, n // len(worlds))
    return [f[0].data for w in worlds for f in render_frames(make_world(w, seed=0), per, *size, seed=1)][:n]


def measure(paths: dict, frames: list[np.ndarray], repeats: int) -> dict[str, dict]:
    """Per path: p50 / p95 ms, frames/s, speed-up over the first path and agreement with it."""
    for path in paths.values():  # warm-up: allocation, graph optimisation
        for rgb in frames[:3]:
            path(rgb)
    times: dict[str, list[float]] = {name: [] for name in paths}
    agree: dict[str, list[float]] = {name: [] for name in paths}
    for _ in range(repeats):
        for rgb in frames:
            reference = None
            for name, path in paths.items():
                start = time.perf_counter()
                result = path(rgb)
                times[name].append(1e3 * (time.perf_counter() - start))
                reference = result.labels if reference is None else reference
                agree[name].append(float((result.labels == reference).mean()))
    base = float(np.median(next(iter(times.values()))))
    out = {}
    for name, samples in times.items():
        p50, p95 = np.percentile(samples, [50, 95])
        out[name] = dict(p50_ms=float(p50), p95_ms=float(p95), fps=1e3 / float(p50), speedup=base / float(p50),
                         agree=float(np.mean(agree[name])))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sge bench seg", description=__doc__.splitlines()[0])
    p.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    p.add_argument("--sizes", nargs="+", default=["320x240", "640x480"])
    p.add_argument("--frames", type=int, default=8)
    p.add_argument("--repeats", type=int, default=10)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="cpu")
    p.add_argument("--out", type=Path, default=Path("results/bench/seg.json"))
    args = p.parse_args(argv)
    try:
        net, _ = weights.load(args.weights, CLASSES)
        device = pick_device(args.device)
    except ValueError as e:
        print(f"sge bench seg: {e}")
        return 2
    torch.set_num_threads(args.threads)
    rows = {}
    for size_text in args.sizes:
        size = tuple(int(v) for v in size_text.split("x"))
        frames = frames_for(size, args.frames)
        paths = {"eager": PlainEager(net, device), "service-eager": Eager(net, device)}
        if device.type == "cpu":
            paths["service-onnx"] = OnnxRuntime(net, args.threads, frames[0])
        rows[size_text] = measure(paths, frames, args.repeats)
    table = Table(title=f"segmentation, batch 1, {args.threads} threads, {device}, {platform.processor() or 'cpu'}")
    for header in ("size", "path", "p50 ms", "p95 ms", "frames/s", "vs eager", "agree"):
        table.add_column(header, justify="right")
    for size_text, results in rows.items():
        for name, r in results.items():
            table.add_row(size_text, name, f"{r['p50_ms']:.2f}", f"{r['p95_ms']:.2f}", f"{r['fps']:.0f}",
                          f"{r['speedup']:.2f}x", f"{100 * r['agree']:.2f}%")
    Console().print(table)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(dict(threads=args.threads, device=str(device), weights=str(args.weights),
                                        frames=args.frames, repeats=args.repeats, results=rows), indent=1))
    return 0
