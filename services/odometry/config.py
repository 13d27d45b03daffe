from typing import Literal

from sge.settings import ServiceSettings, service_config


class OdometryConfig(ServiceSettings):
    model_config = service_config("odometry")

    source: Literal["ground_truth"] = "ground_truth"  # KISS-ICP comes later, selected here
    max_pose_age_s: float = 0.25  # a scan whose nearest pose is older than this is dropped
    pose_buffer: int = 200
