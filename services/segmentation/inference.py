"""Running the trained network on one frame: PyTorch (CUDA or CPU) or ONNX Runtime on the CPU.

``backend: auto`` exports the network to ONNX and keeps ONNX Runtime when its labels agree with the
eager pass on a probe frame (``agreement`` of the pixels, at least ``min_agreement``); otherwise, and on
CUDA, PyTorch with inference mode and channels-last memory.
"""

from __future__ import annotations

import io
import logging
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from services.segmentation import weights
from services.segmentation.network import Deployed

log = logging.getLogger("sge.segmentation")
MIN_AGREEMENT = 0.99


def pick_device(name: str) -> torch.device:
    """``auto``: CUDA when there is one, else the CPU; ``cuda`` without one is an error."""
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("device: cuda asked for, but PyTorch sees no CUDA device (use device: auto or cpu)")
    return torch.device("cuda" if name in ("auto", "cuda") and torch.cuda.is_available() else "cpu")


@dataclass
class Result:
    labels: np.ndarray  # (H, W) uint8
    confidence: np.ndarray  # (H, W) float32, probability of the chosen class


class Eager:
    name = "eager"

    def __init__(self, net: torch.nn.Module, device: torch.device):
        self.device = device
        self.model = Deployed(net).to(device).to(memory_format=torch.channels_last).eval()

    def __call__(self, rgb: np.ndarray) -> Result:
        with torch.inference_mode():
            # a copy: a decoded message's array is read-only, and torch wants to own what it reads
            labels, confidence = self.model(torch.tensor(rgb[None], device=self.device))
        return Result(labels.cpu().numpy(), confidence.cpu().numpy())


class OnnxRuntime:
    name = "onnx"
    device = torch.device("cpu")

    def __init__(self, net: torch.nn.Module, threads: int, probe: np.ndarray):
        import onnxruntime as ort

        buffer = io.BytesIO()
        sample = torch.from_numpy(probe[None])
        with warnings.catch_warnings():  # the TorchScript exporter: ~2 s here, where torch.export takes ~15 s
            warnings.simplefilter("ignore", DeprecationWarning)
            torch.onnx.export(Deployed(net).eval(), (sample,), buffer, dynamo=False, input_names=["rgb"],
                              output_names=["labels", "confidence"], opset_version=17,
                              dynamic_axes={"rgb": {1: "height", 2: "width"}})
        options = ort.SessionOptions()
        options.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        options.log_severity_level = 3
        # no busy-waiting between frames: the other services share these cores
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
        if threads > 0:
            options.intra_op_num_threads = threads
        self.session = ort.InferenceSession(buffer.getvalue(), options, providers=["CPUExecutionProvider"])

    def __call__(self, rgb: np.ndarray) -> Result:
        labels, confidence = self.session.run(None, {"rgb": np.ascontiguousarray(rgb)[None]})
        return Result(labels, confidence)


def probe_frame(height: int = 240, width: int = 320) -> np.ndarray:
    """A fixed, smooth test image (sky over a ground of two colours) for the agreement check."""
    v, u = np.mgrid[0:height, 0:width].astype(np.float32)
    sky = v < height * 0.4
    rgb = np.where(sky[..., None], [140, 185, 230], np.where((u > width / 2)[..., None], [90, 160, 60],
                                                             [150, 150, 145]))
    return np.clip(rgb + 20 * np.sin(u[..., None] / 7 + v[..., None] / 11), 0, 255).astype(np.uint8)


def agreement(a: Result, b: Result) -> float:
    return float((a.labels == b.labels).mean())


def load_segmenter(path: Path, classes, device: str = "auto", backend: str = "auto", threads: int = 0):
    """The callable a service runs; raises ``weights.WeightsError`` or ``ValueError`` with what to do."""
    net, _ = weights.load(path, classes)
    torch_device = pick_device(device)
    if threads > 0:
        torch.set_num_threads(threads)
    eager = Eager(net, torch_device)
    if backend == "eager" or (backend == "auto" and torch_device.type == "cuda"):
        return eager
    if torch_device.type == "cuda":
        raise ValueError("backend: onnx runs on the CPU here; use backend: eager (or auto) with device: cuda")
    probe = probe_frame()
    try:
        onnx = OnnxRuntime(net, threads, probe)
    except Exception as e:  # an exporter or runtime missing or failing is a reason to stay eager
        if backend == "onnx":
            raise ValueError(f"backend: onnx failed: {type(e).__name__}: {e}") from e
        log.warning("ONNX Runtime unavailable (%s: %s); running the eager PyTorch pass", type(e).__name__, e)
        return eager
    share = agreement(eager(probe), onnx(probe))
    if share < MIN_AGREEMENT:
        message = f"ONNX Runtime agrees with the eager pass on {100 * share:.2f} % of pixels"
        if backend == "onnx":
            raise ValueError(message)
        log.warning("%s; running the eager pass", message)
        return eager
    return onnx
