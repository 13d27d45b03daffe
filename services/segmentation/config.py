from typing import Literal

from sge.settings import ServiceSettings, service_config


class SegmentationConfig(ServiceSettings):
    model_config = service_config("segmentation")

    mode: Literal["oracle"] = "oracle"  # the PyTorch model comes later, selected here
