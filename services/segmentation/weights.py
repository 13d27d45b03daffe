"""Weights files: the network's parameters with the class table and shape they were trained for."""

from __future__ import annotations

from pathlib import Path

import torch

from services.segmentation.network import FastSCNN

FORMAT = "sge-segmentation/1"
MAKE_ONE = "make them with `sge seg dataset` then `sge seg train` (README, 'Segmentation')"


class WeightsError(ValueError):
    """A weights file that is missing, unreadable or made for something else."""


def save(path: Path, net: FastSCNN, classes: list[str], width: float, info: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().cpu() for k, v in net.state_dict().items()}
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.save({"format": FORMAT, "arch": "fast_scnn", "width": width, "classes": list(classes), "info": info,
                "state_dict": state}, tmp)
    tmp.replace(path)


def load(path: Path, classes: list[str] | tuple[str, ...]) -> tuple[FastSCNN, dict]:
    """The network in eval mode on the CPU, and the file's ``info``; refuses a file for other classes."""
    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"no segmentation weights at {path}: {MAKE_ONE}")
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for a truncated or foreign file
        raise WeightsError(f"cannot read segmentation weights {path} ({type(e).__name__}: {e}); {MAKE_ONE}") from e
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise WeightsError(f"{path} is not an SGE segmentation weights file (format {FORMAT}); {MAKE_ONE}")
    trained = list(blob["classes"])
    if trained != list(classes):
        raise WeightsError(f"{path} was trained for other classes: {_difference(trained, list(classes))}; "
                           f"retrain for this class table ({MAKE_ONE})")
    net = FastSCNN(len(trained), width=float(blob["width"]))
    try:
        net.load_state_dict(blob["state_dict"])
    except RuntimeError as e:
        raise WeightsError(f"{path} does not fit the network: {e}") from e
    return net.eval(), dict(blob.get("info", {}))


def _difference(trained: list[str], expected: list[str]) -> str:
    if len(trained) != len(expected):
        return f"{len(trained)} classes in the file, {len(expected)} expected ({trained} vs {expected})"
    i = next(i for i, (a, b) in enumerate(zip(trained, expected, strict=True)) if a != b)
    return f"class {i} is {trained[i]!r} in the file, {expected[i]!r} here"
