from pathlib import Path
from typing import Literal

from pydantic import Field

from sge.settings import ServiceSettings, service_config


class RecorderConfig(ServiceSettings):
    model_config = service_config("recorder")

    # the MCAP file to write (never over one that exists), or a folder (no suffix) for a file per start;
    # None: the live view only
    output: Path | None = None
    keys: str = "**"  # which keys under sge/<robot>/ (a Zenoh key expression)
    foxglove: bool = True  # also write the streams a person looks at in Foxglove's schemas
    # images and point clouds in Foxglove's schemas at most this often (per second of log time, by which
    # a viewer plays); 0: every one. The SGE channels always hold every message
    view_rate_hz: float = Field(1.0, ge=0)
    # lz4: less CPU than zstd, larger files (BENCHMARKS.md, "Recording")
    compression: Literal["zstd", "lz4", "none"] = "lz4"
    chunk_bytes: int = Field(4 << 20, gt=0)  # uncompressed bytes per chunk
    flush_period_s: float = Field(2.0, gt=0)  # wall time: at most this much is lost when the recorder is killed
    live_port: int | None = Field(None, ge=0, le=65535)  # serve the Foxglove channels over WebSocket; 0: any port
    live_host: str = "127.0.0.1"


class VizConfig(RecorderConfig):
    """The live view alone (``sge viz``, compose profile ``viz``)."""

    model_config = service_config("viz")

    live_port: int | None = Field(8765, ge=0, le=65535)  # Foxglove's default
