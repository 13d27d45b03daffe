"""The one place a Zenoh session is opened from configuration."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

import zenoh
from pydantic import BaseModel, Field


class TlsSettings(BaseModel):
    root_ca_certificate: Path | None = None
    certificate: Path | None = None  # this end's certificate (listen and connect)
    private_key: Path | None = None
    enable_mtls: bool = False


class ZenohSettings(BaseModel):
    """How a service joins the bus. Defaults: a peer on loopback with multicast scouting off."""

    mode: Literal["peer", "client", "router"] = "peer"
    connect: list[str] = Field(default_factory=list)
    listen: list[str] = Field(default_factory=list)
    multicast_scouting: bool = False
    config_file: Path | None = None  # a zenoh JSON5 file applied first; the fields above override it
    tls: TlsSettings = TlsSettings()
    shared_memory: bool = True
    shm_threshold_bytes: int = 64 * 1024  # messages at least this large are encoded straight into SHM
    shm_pool_bytes: int = 32 * 1024 * 1024  # this process's SHM pool, created on the first large message


def zenoh_config(settings: ZenohSettings) -> zenoh.Config:
    config = zenoh.Config.from_file(str(settings.config_file)) if settings.config_file else zenoh.Config()
    config.insert_json5("mode", json.dumps(settings.mode))
    if settings.connect:
        config.insert_json5("connect/endpoints", json.dumps(settings.connect))
    if settings.listen:
        config.insert_json5("listen/endpoints", json.dumps(settings.listen))
    config.insert_json5("scouting/multicast/enabled", json.dumps(settings.multicast_scouting))
    config.insert_json5("transport/shared_memory/enabled", json.dumps(settings.shared_memory))
    tls = settings.tls
    if tls.root_ca_certificate:
        config.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(tls.root_ca_certificate)))
    if tls.certificate and tls.private_key:
        for side in ("listen", "connect"):
            config.insert_json5(f"transport/link/tls/{side}_certificate", json.dumps(str(tls.certificate)))
            config.insert_json5(f"transport/link/tls/{side}_private_key", json.dumps(str(tls.private_key)))
    if tls.enable_mtls:
        config.insert_json5("transport/link/tls/enable_mtls", "true")
    return config


def open_session(settings: ZenohSettings) -> zenoh.Session:
    return zenoh.open(zenoh_config(settings))
