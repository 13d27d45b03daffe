"""``sge seg train``: train the segmentation network on a ``sge seg dataset`` folder.

Random scale, crop and mirror; class-weighted cross-entropy; AdamW with a one-cycle schedule. A
checkpoint every ``--checkpoint-every`` steps (``--resume`` goes on from it); at the end the weights
with their model card and loss curve PNG beside them, and the history JSON under --out.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import cv2
import numpy as np

from app.seg.scores import binary_iou, confusion, iou, mean_iou, traversable_mask
from schemas.classes import CLASSES

LOG_EVERY = 100


class Shards:
    """Every frame of one split in memory: (N, H, W, 3) RGB and (N, H, W) labels."""

    def __init__(self, root: Path, split: str):
        if not (root / "manifest.json").is_file():
            raise ValueError(f"{root} holds no data set (no manifest.json); make one with `sge seg dataset --out {root}`")
        manifest = json.loads((root / "manifest.json").read_text())
        if manifest["classes"] != list(CLASSES):
            raise ValueError(f"{root} was made for classes {manifest['classes']}, not {list(CLASSES)}")
        stems = [s["stem"] for s in manifest["shards"] if s["split"] == split]
        if not stems:
            raise ValueError(f"{root} has no {split} shards; make them with `sge seg dataset --out {root}`")
        self.rgb = np.concatenate([np.load(root / f"{s}.rgb.npy") for s in stems])
        self.labels = np.concatenate([np.load(root / f"{s}.labels.npy") for s in stems])
        self.pixels = np.array([manifest["pixels"].get(name, 0) for name in CLASSES], float)

    def __len__(self) -> int:
        return len(self.rgb)

    def batch(self, n: int, crop: tuple[int, int], scale: tuple[float, float],
              rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """n random frames, each scaled within ``scale``, cropped to ``crop`` (w, h) and mirrored half the time
        (scaled at least to the crop: a smaller scale stretches to fit)."""
        w, h = crop
        rgb, labels = np.empty((n, h, w, 3), np.uint8), np.empty((n, h, w), np.uint8)
        for k, i in enumerate(rng.integers(0, len(self), n)):
            s = rng.uniform(*scale)
            size = (max(w, round(self.rgb.shape[2] * s)), max(h, round(self.rgb.shape[1] * s)))
            image = cv2.resize(self.rgb[i], size, interpolation=cv2.INTER_LINEAR)
            label = cv2.resize(self.labels[i], size, interpolation=cv2.INTER_NEAREST)
            x, y = rng.integers(0, size[0] - w + 1), rng.integers(0, size[1] - h + 1)
            image, label = image[y:y + h, x:x + w], label[y:y + h, x:x + w]
            if rng.random() < 0.5:
                image, label = image[:, ::-1], label[:, ::-1]
            rgb[k], labels[k] = image, label
        return rgb, labels


def class_weights(pixels: np.ndarray) -> np.ndarray:
    """Square root of median frequency over frequency, within [0.2, 10]; 0 for a class never seen."""
    freq = pixels / pixels.sum()
    seen = freq > 0
    w = np.zeros_like(freq)
    w[seen] = np.clip(np.sqrt(np.median(freq[seen]) / freq[seen]), 0.2, 10.0)
    return w


def to_tensor(rgb: np.ndarray, device):
    import torch

    return torch.from_numpy(rgb).to(device).permute(0, 3, 1, 2).float().div_(255.0).contiguous(
        memory_format=torch.channels_last)


def evaluate(net, shards: Shards, device, stride: int = 3) -> dict:
    """mIoU and traversable IoU on every ``stride``-th frame, at full size."""
    import torch

    n = len(CLASSES)
    conf = np.zeros((n, n), np.int64)
    net.eval()
    with torch.inference_mode():
        for i in range(0, len(shards), stride):
            pred = net(to_tensor(shards.rgb[i:i + 1], device))[0].argmax(0).cpu().numpy()
            conf += confusion(shards.labels[i], pred, n)
    net.train()
    return dict(miou=mean_iou(conf), trav_iou=binary_iou(conf, traversable_mask()),
                iou={c: round(float(v), 4) for c, v in zip(CLASSES, iou(conf), strict=True) if np.isfinite(v)})


def plot(history: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    steps, loss = np.array(history["loss"]).T if history["loss"] else (np.zeros(0), np.zeros(0))
    ax.plot(steps, loss, lw=0.5, alpha=0.3, c="C0")
    window = min(100, len(loss)) or 1
    ax.plot(steps[window - 1:], np.convolve(loss, np.ones(window) / window, "valid"), c="C0",
            label=f"train loss ({window}-step mean)")
    ax.set_xlabel("step")
    ax.set_ylabel("cross-entropy")
    ax.set_yscale("log")
    if history["val"]:
        twin = ax.twinx()
        twin.plot([v["step"] for v in history["val"]], [v["miou"] for v in history["val"]], "o-", c="C1",
                  label="val mIoU")
        twin.set_ylabel("val mIoU")
        twin.set_ylim(0, 1)
    fig.legend(loc="upper center", ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def model_card(path: Path, args, history: dict, seconds: float, device: str, manifest: dict) -> None:
    last = history["val"][-1] if history["val"] else {}
    worlds = sorted({s["world"] for s in manifest["shards"]})
    seeds = {split: sorted({s["seed"] for s in manifest["shards"] if s["split"] == split}) for split in ("train", "val")}
    per_class = "\n".join(f"| {c} | {v:.3f} |" for c, v in last.get("iou", {}).items())
    path.write_text(f"""# Segmentation model card: {args.weights.name}

- Network: Fast-SCNN class (`services/segmentation/network.py`), width {args.width}, trained from scratch.
- Classes ({len(CLASSES)}, in order): {", ".join(CLASSES)}.
- Data: `sge seg dataset` (varied looks: {manifest["varied"]}), {manifest["width"]}x{manifest["height"]}, worlds
  {", ".join(worlds)}; train seeds {_span(seeds["train"])}, validation seeds {_span(seeds["val"])} (split by world seed).
- Command: `{args.command}`
- Seed {args.seed}; {history["step"]} steps of batch {args.batch} at {args.crop[0]}x{args.crop[1]} crops;
  {seconds / 60:.1f} min on {device} ({args.threads} threads); date {datetime.now(UTC).date().isoformat()}.
- Validation (every 3rd frame of the validation seeds, full size): mIoU {last.get("miou", float("nan")):.3f},
  traversable-vs-rest IoU {last.get("trav_iou", float("nan")):.3f}. For held-out worlds and seeds run `sge seg eval`.
- Loss curve and validation mIoU: `{args.weights.with_suffix(".loss.png").name}`.

| class | val IoU |
|---|---|
{per_class}
""")


def _span(seeds: list[int]) -> str:
    return f"{seeds[0]}-{seeds[-1]}" if seeds else "none"


def parse(argv: list[str] | None) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="sge seg train", description=__doc__.splitlines()[0])
    p.add_argument("--data", type=Path, default=Path("results/seg/dataset"))
    p.add_argument("--out", type=Path, default=Path("results/seg/train"), help="checkpoint, curve, history")
    p.add_argument("--weights", type=Path, help="the weights file to write (default OUT/fast_scnn.pt)")
    p.add_argument("--steps", type=int, default=8000)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--crop", type=int, nargs=2, default=(192, 144), metavar=("W", "H"))
    p.add_argument("--scale", type=float, nargs=2, default=(0.6, 1.3), metavar=("MIN", "MAX"),
                   help="random rescale before the crop (0.5: a 160 x 120 camera's view of a 320 x 240 frame)")
    p.add_argument("--lr", type=float, default=4e-3)
    p.add_argument("--width", type=float, default=1.0, help="channel multiplier of the network")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--device", choices=("auto", "cpu", "cuda"), default="auto")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--val-every", type=int, default=1000)
    p.add_argument("--checkpoint-every", type=int, default=200)
    p.add_argument("--max-minutes", type=float, default=0.0, help="stop (and write weights) after this long")
    p.add_argument("--resume", action="store_true", help="go on from OUT/checkpoint.pt")
    argv = sys.argv[1:] if argv is None else argv
    args = p.parse_args(argv)
    args.weights = args.weights or args.out / "fast_scnn.pt"
    args.command = shlex.join(["sge", "seg", "train", *argv])
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    import torch
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    from services.segmentation import weights
    from services.segmentation.inference import pick_device
    from services.segmentation.network import FastSCNN

    try:
        train, val = Shards(args.data, "train"), Shards(args.data, "val")
        device = pick_device(args.device)
    except (ValueError, OSError) as e:
        print(f"sge seg train: {e}")
        return 2
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    net = FastSCNN(len(CLASSES), width=args.width).to(device).to(memory_format=torch.channels_last)
    opt = torch.optim.AdamW(net.parameters(), lr=args.lr, weight_decay=1e-4)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=args.lr, total_steps=args.steps, pct_start=0.05)
    loss_fn = torch.nn.CrossEntropyLoss(weight=torch.tensor(class_weights(train.pixels), dtype=torch.float32,
                                                            device=device))
    rng = np.random.default_rng(args.seed)
    history: dict = {"step": 0, "steps": args.steps, "seconds": 0.0, "loss": [], "val": []}
    checkpoint = args.out / "checkpoint.pt"
    if args.resume:
        if not checkpoint.is_file():
            print(f"sge seg train: no checkpoint at {checkpoint} to resume")
            return 2
        state = torch.load(checkpoint, map_location=device, weights_only=False)
        if state["history"]["steps"] != args.steps:
            print(f"sge seg train: the checkpoint plans {state['history']['steps']} steps; resume with that --steps")
            return 2
        net.load_state_dict(state["net"])
        opt.load_state_dict(state["opt"])
        sched.load_state_dict(state["sched"])
        history, rng.bit_generator.state = state["history"], state["rng"]
        print(f"resumed at step {history['step']} of {args.steps}")
    args.out.mkdir(parents=True, exist_ok=True)

    def save_checkpoint() -> None:
        tmp = checkpoint.with_suffix(".tmp")
        torch.save({"net": net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(),
                    "history": history, "rng": rng.bit_generator.state}, tmp)
        tmp.replace(checkpoint)

    print(f"training on {len(train)} frames ({len(val)} for validation), {device}, {args.steps} steps")
    started, base_seconds, first_step = time.perf_counter(), history["seconds"], history["step"]
    columns = (TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total}"),
               TextColumn("loss {task.fields[loss]:.3f}"), TimeElapsedColumn(), TimeRemainingColumn())
    net.train()
    with Progress(*columns) as bar:  # a bar on a terminal; a line every LOG_EVERY steps in a log file
        to_file = not bar.console.is_terminal
        task = bar.add_task("train", total=args.steps, completed=history["step"], loss=float("nan"))
        while history["step"] < args.steps:
            rgb, labels = train.batch(args.batch, tuple(args.crop), tuple(args.scale), rng)
            loss = loss_fn(net(to_tensor(rgb, device)), torch.from_numpy(labels).to(device).long())
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            history["step"] += 1
            history["seconds"] = base_seconds + time.perf_counter() - started
            step = history["step"]
            value = loss.item()
            history["loss"].append((step, round(value, 5)))
            bar.update(task, completed=step, loss=value)
            if to_file and step % LOG_EVERY == 0:
                rate = (step - first_step) / max(time.perf_counter() - started, 1e-9)
                bar.console.print(f"step {step}/{args.steps} loss {value:.3f} {rate:.2f} steps/s, "
                                  f"{(args.steps - step) / rate / 60:.0f} min left")
            out_of_time = args.max_minutes > 0 and history["seconds"] > 60 * args.max_minutes
            if step % args.val_every == 0 or step == args.steps or out_of_time:
                history["val"].append({"step": step, **evaluate(net, val, device)})
                v = history["val"][-1]
                bar.console.print(f"step {step}: val mIoU {v['miou']:.3f}, traversable IoU {v['trav_iou']:.3f}")
            if step % args.checkpoint_every == 0 or step == args.steps or out_of_time:
                save_checkpoint()
            if out_of_time:
                bar.console.print(f"stopped by --max-minutes at step {step} of {args.steps}")
                break
    net.eval()
    manifest = json.loads((args.data / "manifest.json").read_text())
    info = {"command": args.command, "seed": args.seed, "steps": history["step"], "val": history["val"][-1]}
    weights.save(args.weights, net, list(CLASSES), args.width, info)
    model_card(args.weights.with_suffix(".md"), args, history, history["seconds"], str(device), manifest)
    plot(history, args.weights.with_suffix(".loss.png"))
    (args.out / "history.json").write_text(json.dumps(history))
    v = history["val"][-1]
    print(f"wrote {args.weights} ({args.weights.stat().st_size / 1e6:.1f} MB), its card and loss curve beside it")
    print(f"val_miou={v['miou']:.4f} val_trav_iou={v['trav_iou']:.4f} steps={history['step']}")
    return 0
