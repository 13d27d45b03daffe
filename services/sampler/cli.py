"""``sge sampler explain``: U, P and the Fig. 3 panels of one saved frame, for checking by hand."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np
import yaml
from pydantic import ValidationError

from schemas import CameraInfo
from schemas.classes import CLASSES
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler, SamplerError
from services.sampler.panels import figure3


class InputError(ValueError):
    """A file that cannot be read as what its option says."""


def read_labels(path: Path) -> np.ndarray:
    labels = np.load(path) if path.suffix == ".npy" else cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if labels is None:
        raise InputError(f"{path}: cannot read the image")
    if labels.ndim != 2:
        raise InputError(f"{path}: a label image holds one class id per pixel (one channel), got shape {labels.shape}")
    if labels.dtype != np.uint8:
        if labels.min() < 0 or labels.max() > 255:
            raise InputError(f"{path}: class ids must be 0..255")
        labels = labels.astype(np.uint8)
    return labels


def read_depth(path: Path) -> np.ndarray:
    """``.npy`` in metres; 16-bit PNG in millimetres (0 = no return)."""
    if path.suffix == ".npy":
        return np.asarray(np.load(path), dtype=np.float32)
    depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if depth is None:
        raise InputError(f"{path}: cannot read the image")
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise InputError(f"{path}: a depth PNG is one 16-bit channel in millimetres, got {depth.dtype} {depth.shape}")
    return depth.astype(np.float32) / 1000.0


def read_mapping(path: Path) -> dict:
    text = path.read_text()
    data = json.loads(text) if path.suffix == ".json" else yaml.safe_load(text)
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a mapping at the top level")
    return data


def read_intrinsics(path: Path, shape: tuple[int, int]) -> CameraInfo:
    """fx, fy, cx, cy (and optionally width, height, depth_min, depth_max), or a 3 x 3 ``K``."""
    data = read_mapping(path)
    k = data.pop("K", data.pop("k", data.pop("camera_matrix", None)))
    if isinstance(k, dict):  # ROS camera_info YAML: camera_matrix: {rows, cols, data}
        k = k.get("data")
    if k is not None:
        k = np.asarray(k, dtype=np.float64).reshape(3, 3)
        data.update(fx=k[0, 0], fy=k[1, 1], cx=k[0, 2], cy=k[1, 2])
    data.setdefault("width", data.pop("image_width", shape[1]))
    data.setdefault("height", data.pop("image_height", shape[0]))
    fields = set(CameraInfo.model_fields) - {"header", "mount"}
    return CameraInfo(**{key: value for key, value in data.items() if key in fields})


def read_roles(path: Path) -> tuple[SamplerConfig, list[str]]:
    """The sampler's configuration keys (roles, coefficients...) plus an optional ``class_names`` list."""
    data = read_mapping(path)
    classes = data.pop("class_names", None) or list(CLASSES)
    return SamplerConfig(**data), [str(c) for c in classes]


def explain(args: argparse.Namespace) -> int:
    labels = read_labels(args.labels)
    depth = read_depth(args.depth)
    camera = read_intrinsics(args.intrinsics, labels.shape)
    config, classes = read_roles(args.roles)
    overrides = {k: v for k, v in (("seed", args.seed), ("m", args.m)) if v is not None}
    config = config.updated(overrides) if overrides else config
    selection = Sampler(config).select(labels, depth, classes, camera)

    args.out.mkdir(parents=True, exist_ok=True)
    panels = figure3(labels, classes, selection.U, selection.pixels)
    cv2.imwrite(str(args.out / "panels.png"), cv2.cvtColor(panels, cv2.COLOR_RGB2BGR))
    np.save(args.out / "U.npy", selection.U)
    np.save(args.out / "P.npy", selection.P)
    samples = {
        "pixels_uv": selection.pixels.tolist(),
        "utility": selection.utility.tolist(),
        "depth_m": selection.depth.tolist(),
        "sum_U": selection.total,
        "reason": selection.reason,
        "classes_without_role": list(selection.unknown_present),
    }
    (args.out / "samples.json").write_text(json.dumps(samples, indent=2))
    print(f"wrote {args.out}/panels.png, U.npy, P.npy, samples.json: {len(selection.pixels)} pixels sampled, "
          f"sum U = {selection.total:.6g}" + (f" ({selection.reason})" if selection.reason else ""))
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="sge sampler", description="sampler tools")
    sub = p.add_subparsers(dest="command", required=True)
    e = sub.add_parser("explain", help="utility, distribution and the Fig. 3 panels of a saved frame")
    e.add_argument("--labels", type=Path, required=True, help="label PNG (class ids, 8-bit) or .npy")
    e.add_argument("--depth", type=Path, required=True, help="16-bit PNG in millimetres or .npy in metres")
    e.add_argument("--intrinsics", type=Path, required=True, help="JSON/YAML: fx, fy, cx, cy or K")
    e.add_argument("--roles", type=Path, required=True, help="YAML: roles, coefficients, optional class_names")
    e.add_argument("--out", type=Path, default=Path("sampler_explain"), help="output folder")
    e.add_argument("--seed", type=int, help="sampler seed (default: the roles file's, else 0)")
    e.add_argument("--m", type=int, help="pixels to sample (default: the roles file's, else 8)")
    return p


def main(argv: list[str]) -> int:
    args = parser().parse_args(argv)
    try:
        return explain(args)
    except (OSError, InputError, SamplerError, ValidationError, ValueError, yaml.YAMLError) as e:
        print(f"sge sampler {args.command}: {e}", file=sys.stderr)
        return 2
