"""``sge seg eval``: how well the weights segment a world's camera, on seeds of its choosing.

Frames are the simulator's camera as a mission sees it (``--vary`` for the data set's varied looks), at
drivable poses of each seed's world, segmented as the service would (same backend choice). Writes
``confusion.png`` and ``worst.png`` (RGB | truth | prediction of the worst frames) and ``scores.json``
under --out; the last line printed is ``mIoU=… trav_iou=… frames=N``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from app.seg.dataset import Variation, load, render_shard, seed_range
from app.seg.scores import binary_iou, confusion, iou, mean_iou, traversable_mask
from schemas.classes import CLASSES
from sim_bridge.config import CameraSettings
from sim_bridge.palette import palette_array


def score(segment, world: str, seeds: range, frames: int, camera: CameraSettings, variation: Variation):
    """Confusion matrix over all frames, and (frame mIoU, rgb, truth, prediction) of each frame."""
    n = len(CLASSES)
    total = np.zeros((n, n), np.int64)
    per_frame = []
    for seed in seeds:
        rgb, truth = render_shard(load(world, seed), frames, camera, variation, np.random.default_rng([seed, 11]))
        for image, label in zip(rgb, truth, strict=True):
            pred = segment(image).labels
            conf = confusion(label, pred, n)
            total += conf
            per_frame.append((mean_iou(conf), image, label, pred))
    return total, per_frame


def plot_confusion(conf: np.ndarray, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    present = (conf.sum(0) + conf.sum(1)) > 0
    c = conf[np.ix_(present, present)].astype(float)
    c /= np.maximum(c.sum(1, keepdims=True), 1)
    names = [name for name, p in zip(CLASSES, present, strict=True) if p]
    fig, ax = plt.subplots(figsize=(1 + 0.55 * len(names), 0.8 + 0.5 * len(names)))
    ax.imshow(c, vmin=0, vmax=1, cmap="Blues")
    for i in range(len(names)):
        for j in range(len(names)):
            if c[i, j] >= 0.005:
                ax.text(j, i, f"{c[i, j]:.2f}", ha="center", va="center", fontsize=7,
                        color="white" if c[i, j] > 0.5 else "black")
    ax.set_xticks(range(len(names)), names, rotation=60, ha="right")
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true (rows sum to 1)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write_worst(per_frame: list, path: Path, count: int = 6) -> None:
    import cv2

    palette = palette_array()
    worst = sorted(per_frame, key=lambda f: f[0])[:count]
    rows = [np.hstack([rgb, palette[truth], palette[pred]]) for _, rgb, truth, pred in worst]
    cv2.imwrite(str(path), np.vstack(rows)[:, :, ::-1])


def main(argv: list[str] | None = None) -> int:
    from services.segmentation.config import DEFAULT_WEIGHTS

    p = argparse.ArgumentParser(prog="sge seg eval", description=__doc__.splitlines()[0])
    p.add_argument("--world", required=True, help="generator name or mesh file")
    p.add_argument("--seeds", type=seed_range, default=range(0, 5), help="A-B, inclusive (default 0-4)")
    p.add_argument("--weights", type=Path, default=DEFAULT_WEIGHTS)
    p.add_argument("--frames", type=int, default=30, help="frames per seed")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--vary", action="store_true", help="the data set's varied looks and cameras")
    p.add_argument("--backend", choices=("auto", "eager", "onnx"), default="auto")
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto")
    p.add_argument("--out", type=Path, help="default results/seg/eval/<world>")
    args = p.parse_args(argv)
    from services.segmentation.inference import load_segmenter

    try:
        segment = load_segmenter(args.weights, CLASSES, args.device, args.backend, threads=2)
        conf, per_frame = score(segment, args.world, args.seeds, args.frames,
                                CameraSettings(width=args.width, height=args.height), Variation(enabled=args.vary))
    except (ValueError, OSError) as e:
        print(f"sge seg eval: {e}")
        return 2
    out = args.out or Path("results/seg/eval") / Path(args.world).stem
    out.mkdir(parents=True, exist_ok=True)
    per_class = iou(conf)
    present = conf.sum(1) > 0
    print(f"{args.world}, seeds {args.seeds.start}-{args.seeds.stop - 1}, {len(per_frame)} frames, {args.weights.name}"
          f" ({segment.name})")
    print(f"{'class':<13} {'IoU':>6} {'pixels':>7}")
    for i, name in enumerate(CLASSES):
        if present[i]:
            print(f"{name:<13} {per_class[i]:6.3f} {100 * conf[i].sum() / conf.sum():6.2f}%")
    miou, trav = mean_iou(conf), binary_iou(conf, traversable_mask())
    plot_confusion(conf, out / "confusion.png")
    write_worst(per_frame, out / "worst.png")
    scores = dict(world=args.world, seeds=[args.seeds.start, args.seeds.stop - 1], frames=len(per_frame),
                  weights=str(args.weights), backend=segment.name, miou=miou, trav_iou=trav,
                  iou={c: float(v) for c, v, p_ in zip(CLASSES, per_class, present, strict=True) if p_})
    (out / "scores.json").write_text(json.dumps(scores, indent=1))
    print(f"wrote {out / 'confusion.png'}, {out / 'worst.png'}, {out / 'scores.json'}")
    print(f"mIoU={miou:.4f} trav_iou={trav:.4f} frames={len(per_frame)}")
    return 0
