"""Configuration every service shares: typed defaults, an optional YAML file, ``SGE_<SERVICE>_...`` overrides.

No transport here: a service's config (and so its core) imports without Zenoh.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Self

import yaml
from pydantic import BaseModel, Field, ValidationError
from pydantic_settings import BaseSettings, PydanticBaseSettingsSource, SettingsConfigDict


class TlsSettings(BaseModel):
    root_ca_certificate: Path | None = None
    certificate: Path | None = None  # this end's certificate (listen and connect)
    private_key: Path | None = None
    enable_mtls: bool = False


class ZenohSettings(BaseModel):
    """How a service joins the bus (``sge.bus.session`` applies it). Defaults: a peer on loopback with
    multicast scouting off."""

    mode: Literal["peer", "client", "router"] = "peer"
    connect: list[str] = Field(default_factory=list)
    listen: list[str] = Field(default_factory=list)
    multicast_scouting: bool = False
    config_file: Path | None = None  # a zenoh JSON5 file applied first; the fields above override it
    tls: TlsSettings = TlsSettings()
    shared_memory: bool = True
    shm_threshold_bytes: int = 64 * 1024  # messages at least this large are encoded straight into SHM
    shm_pool_bytes: int = 32 * 1024 * 1024  # this process's SHM pool, created on the first large message


class ServiceSettings(BaseSettings):
    """Subclass per service with ``model_config = service_config("sampler")``."""

    model_config = SettingsConfigDict(env_prefix="SGE_", env_nested_delimiter="__", extra="forbid")

    robot: str = "robot"
    zenoh: ZenohSettings = ZenohSettings()
    diagnostics_period_s: float = 1.0
    log_level: str = "INFO"
    # Handle messages only when, and in the order, a sequencing simulator says (sge run --lockstep):
    # the mission then runs as on the in-memory bus, message for message.
    sequenced: bool = False

    @classmethod
    def settings_customise_sources(
        cls, settings_cls, init_settings, env_settings, dotenv_settings, file_secret_settings
    ) -> tuple[PydanticBaseSettingsSource, ...]:
        # Environment beats the YAML file (passed as init values), which beats the defaults.
        return env_settings, init_settings

    @classmethod
    def load(cls, path: Path | None = None, **overrides: Any) -> Self:
        """The file's values over the defaults, ``overrides`` over both; ``ConfigError`` names the file
        and the failing key."""
        values = {} if path is None else read_yaml(path)
        # Merge onto the defaults, so a partial mapping (one entry of a table) keeps the rest of it.
        defaults = cls.model_construct().model_dump()
        try:
            return cls(**deep_merge(deep_merge(defaults, values), overrides))
        except ValidationError as e:
            raise ConfigError(f"{path or cls.__name__}: {one_line(e)}") from None

    def updated(self, values: dict[str, Any]) -> Self:
        """A validated copy with ``values`` merged in (a run-time configuration message)."""
        return type(self).model_validate(deep_merge(self.model_dump(), values))

    def to_yaml(self) -> str:
        return yaml.safe_dump(self.model_dump(mode="json"), sort_keys=False)


class ConfigError(ValueError):
    """A configuration that cannot be used, in one line: the file with line and column, or the failing key."""


def read_yaml(path: Path) -> dict[str, Any]:
    """A YAML file's top-level mapping (empty for an empty file)."""
    try:
        loaded = yaml.safe_load(Path(path).read_text())
    except OSError as e:
        raise ConfigError(f"{path}: cannot read it ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise ConfigError(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from None
    except yaml.MarkedYAMLError as e:
        mark = e.problem_mark or e.context_mark
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        raise ConfigError(f"{where}: {e.problem or e.context}") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"{path}: {' '.join(str(e).split())}") from None
    if loaded is None:
        return {}
    if not isinstance(loaded, dict):
        raise ConfigError(f"{path}: expected a mapping at the top level, got {type(loaded).__name__}")
    return loaded


def one_line(error: ValidationError) -> str:
    """Each failing key with pydantic's reason (and the value, when it is short), on one line."""
    parts = []
    for e in error.errors():
        key = ".".join(map(str, e["loc"])) or "(top level)"
        value = e.get("input")
        shown = f" (got {value!r})" if isinstance(value, str | int | float | bool) and len(repr(value)) <= 60 else ""
        parts.append(f"{key}: {e['msg']}{shown}")
    return "; ".join(parts)


def service_config(service: str) -> SettingsConfigDict:
    return SettingsConfigDict(env_prefix=f"SGE_{service.upper()}_", env_nested_delimiter="__", extra="forbid")


def deep_merge(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in update.items():
        out[k] = deep_merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out
