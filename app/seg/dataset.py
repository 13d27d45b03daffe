"""``sge seg dataset``: RGB + label frames for training segmentation, many worlds and seeds, many looks.

Every world seed gets its own look (class colours, textures, sun, sky, haze: ``random_look``), and every
frame its own camera (height, pitch, field of view) and its own exposure, gamma, blur and noise; a share
of the seeds keeps the simulator's own look, which is what a mission's camera sees. The split is by world
seed: ``train`` and ``val`` seeds come from disjoint ranges, and evaluation uses seeds below both.

Layout under --out: one shard per world and seed, ``<split>/<world>-<seed>.rgb.npy`` ((n, H, W, 3) uint8)
and ``.labels.npy`` ((n, H, W) uint8 class ids), and ``manifest.json`` (classes, shards, pixels per class).
A run into a folder that has shards (an interrupted one) keeps them; remove the folder to start over.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from schemas.classes import CLASSES
from sim_bridge.config import CameraSettings
from sim_bridge.dataset import sample_poses
from sim_bridge.render import DEFAULT_LOOK, Look, random_look
from sim_bridge.sensors import Camera, base_matrix
from sim_bridge.world import World

GENERATED = ("box", "campus", "forest_trail", "mine", "indoor")
RARE = np.isin(CLASSES, ("mud", "rock", "door", "tree_trunk", "sign"))  # each under 1 % of random frames' pixels
CAMERAS_PER_SHARD = 5  # mounts, pitches and fields of view drawn per world seed
TRAIN_SEEDS = 1000  # first seed of the training range; validation starts at VAL_SEEDS
VAL_SEEDS = 2000


@dataclass(frozen=True)
class Variation:
    """How far a data set's frames stray from the simulator's camera (False: not at all)."""

    enabled: bool = True
    default_look_share: float = 0.25

    def look(self, rng: np.random.Generator) -> Look:
        if not self.enabled or rng.random() < self.default_look_share:
            return DEFAULT_LOOK
        return random_look(rng)

    def camera(self, base: CameraSettings, rng: np.random.Generator) -> Camera:
        if not self.enabled:
            return Camera(base)
        x, y, _ = base.mount_xyz
        return Camera(base.model_copy(update=dict(
            mount_xyz=(x, y, float(rng.uniform(0.3, 1.2))), pitch_deg=float(rng.uniform(0.0, 25.0)),
            hfov_deg=float(rng.uniform(70.0, 100.0)), rgb_noise=float(rng.uniform(0.0, 6.0)))))

    def degrade(self, rgb: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """Exposure, gamma and defocus or motion blur, as a real camera varies from frame to frame."""
        if not self.enabled:
            return rgb
        x = rgb.astype(np.float32) / 255.0
        x = np.clip(x * rng.uniform(0.6, 1.4), 0, 1) ** rng.uniform(0.8, 1.25)
        if rng.random() < 0.4:
            sigma = rng.uniform(0.3, 1.5)
            x = cv2.GaussianBlur(x, (0, 0), sigma)
        return np.round(x * 255.0).astype(np.uint8)


def load(world: str, seed: int) -> World:
    from sim_bridge.worlds import load_world, make_world

    if world == "box":  # the box is the same every seed unless it has mud
        return make_world("box", seed=seed, mud=bool(seed % 2), interior_wall=bool(seed % 3 == 0))
    return load_world(world, seed=seed)


def render_shard(world: World, frames: int, base: CameraSettings, variation: Variation,
                 rng: np.random.Generator, rare_share: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(frames, H, W, 3) RGB and (frames, H, W) labels at drivable poses, in one look. With ``rare_share``
    that share of the frames are, of three times as many rendered, those with most pixels of rare classes."""
    look = variation.look(rng)
    drawn = frames * 3 if rare_share > 0 else frames
    rgb = np.empty((drawn, base.height, base.width, 3), np.uint8)
    labels = np.empty((drawn, base.height, base.width), np.uint8)
    cameras = [variation.camera(base, rng) for _ in range(CAMERAS_PER_SHARD)]  # a camera is costly to make
    for i, (x, y, z, yaw) in enumerate(sample_poses(world, drawn, rng)):
        frame = cameras[i % len(cameras)].render(world, base_matrix(x, y, z, yaw), rng, look)
        rgb[i], labels[i] = variation.degrade(frame.rgb, rng), frame.labels
    if drawn == frames:
        return rgb, labels
    rare = RARE[labels].sum(axis=(1, 2))
    n_rare = int(round(rare_share * frames))
    by_rare = np.argsort(-rare, kind="stable")
    keep = np.r_[by_rare[:n_rare], rng.choice(by_rare[n_rare:], frames - n_rare, replace=False)]
    return rgb[keep], labels[keep]


def build(out: Path, worlds: list[str], seeds: dict[str, range], frames: int, base: CameraSettings,
          variation: Variation, rare_share: float, log=print) -> dict:
    """Write every shard and the manifest; returns the manifest."""
    shards, counts = [], np.zeros(len(CLASSES), np.int64)
    for split, split_seeds in seeds.items():
        (out / split).mkdir(parents=True, exist_ok=True)
        for world_name in worlds:
            for seed in split_seeds:
                stem = f"{split}/{Path(world_name).stem}-{seed}"
                labels = _existing(out / f"{stem}.labels.npy", frames, base)
                if labels is None:  # not there yet, or made for another size: render it
                    rgb, labels = render_shard(load(world_name, seed), frames, base, variation,
                                               np.random.default_rng([seed, 7]), rare_share)
                    np.save(out / f"{stem}.rgb.npy", rgb)
                    np.save(out / f"{stem}.labels.npy", labels)
                pixels = np.bincount(labels.ravel(), minlength=len(CLASSES))
                counts += pixels
                shards.append(dict(stem=stem, split=split, world=world_name, seed=seed, frames=frames))
                log(f"{stem}: {frames} frames")
    manifest = dict(classes=list(CLASSES), width=base.width, height=base.height, varied=variation.enabled,
                    rare_share=rare_share,
                    shards=shards, pixels={CLASSES[i]: int(c) for i, c in enumerate(counts) if c})
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    return manifest


def _existing(path: Path, frames: int, base: CameraSettings) -> np.ndarray | None:
    """The labels of a shard an earlier, interrupted run wrote, if it fits."""
    if not path.is_file() or not path.with_name(path.name.replace(".labels", ".rgb")).is_file():
        return None
    labels = np.load(path, mmap_mode="r")
    return np.asarray(labels) if labels.shape == (frames, base.height, base.width) else None


def seed_range(text: str) -> range:
    """``A-B`` (inclusive) or ``A``."""
    first, _, last = text.partition("-")
    try:
        a, b = int(first), int(last or first)
    except ValueError:
        raise argparse.ArgumentTypeError(f"seeds must be A-B or A, not {text!r}") from None
    if b < a:
        raise argparse.ArgumentTypeError(f"seed range {text!r} is empty")
    return range(a, b + 1)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="sge seg dataset", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=Path("results/seg/dataset"))
    p.add_argument("--worlds", nargs="+", default=list(GENERATED), help="generator names or mesh files")
    p.add_argument("--train-seeds", type=int, default=40, help=f"seeds per world from {TRAIN_SEEDS}")
    p.add_argument("--val-seeds", type=int, default=4, help=f"seeds per world from {VAL_SEEDS}")
    p.add_argument("--frames", type=int, default=30, help="frames per world seed")
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--plain", action="store_true", help="the simulator's camera and look only, no variation")
    p.add_argument("--rare-share", type=float, default=0.5,
                   help="share of frames picked for rare classes (mud, rock, door, trunk, sign)")
    args = p.parse_args(argv)
    if min(args.frames, args.width, args.height, args.train_seeds) <= 0 or args.val_seeds < 0:
        print("sge seg dataset: --frames, --width, --height and --train-seeds must be positive")
        return 2
    seeds = {"train": range(TRAIN_SEEDS, TRAIN_SEEDS + args.train_seeds),
             "val": range(VAL_SEEDS, VAL_SEEDS + args.val_seeds)}
    started = time.perf_counter()
    try:
        manifest = build(args.out, args.worlds, seeds, args.frames, CameraSettings(width=args.width, height=args.height),
                         Variation(enabled=not args.plain), args.rare_share)
    except (ValueError, OSError) as e:
        print(f"sge seg dataset: {e}")
        return 2
    total = sum(manifest["pixels"].values())
    share = ", ".join(f"{name} {100 * n / total:.1f}%" for name, n in manifest["pixels"].items())
    print(f"{len(manifest['shards'])} shards, {sum(s['frames'] for s in manifest['shards'])} frames in "
          f"{time.perf_counter() - started:.0f} s -> {args.out}\npixels: {share}")
    return 0
