from pathlib import Path
from typing import Literal

from pydantic import Field

from sge.settings import ServiceSettings, service_config

DEFAULT_WEIGHTS = Path(__file__).parent / "weights" / "fast_scnn.pt"


class SegmentationConfig(ServiceSettings):
    model_config = service_config("segmentation")

    # model: the trained network on the camera's RGB; oracle: the simulator's own labels (benchmarks only)
    mode: Literal["oracle", "model"] = "oracle"
    weights: Path = DEFAULT_WEIGHTS  # made by `sge seg train`; carries its class table
    device: Literal["auto", "cpu", "cuda"] = "auto"
    backend: Literal["auto", "eager", "onnx"] = "auto"  # auto: ONNX Runtime on the CPU when it agrees
    threads: int = Field(2, ge=0)  # inference threads (0: the runtime's default)
    confidence: bool = True  # publish the chosen class's probability with the labels (the sampler's min_confidence)
    # A frame this dark or bright on average (8-bit levels) with almost no contrast says nothing: dropped.
    blank_level: float = Field(3.0, ge=0, le=127)
    blank_contrast: float = Field(2.0, ge=0)
