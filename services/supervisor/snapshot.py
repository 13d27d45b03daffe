"""A ``MissionState`` as plain JSON-able data and back, field by field from the declared types.

A new field of ``MissionState`` (or of the goals in it) is saved and restored without a change here,
as long as its type is one of those ``codec`` knows. A field missing from a file restores to its
default, so a file written before the field existed still loads.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable
from enum import Enum
from typing import Any

import numpy as np

from services.supervisor.mission import MissionState

Encode = Callable[[Any], Any]
Decode = Callable[[Any], Any]


def _same(value: Any) -> Any:
    return value


def codec(tp: Any) -> tuple[Encode, Decode]:
    """To plain data and back, for a declared type."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        (inner,) = (a for a in args if a is not type(None))  # only ``X | None``
        enc, dec = codec(inner)
        return (lambda v: None if v is None else enc(v)), (lambda d: None if d is None else dec(d))
    if origin is list:
        enc, dec = codec(args[0])
        return (lambda v: [enc(x) for x in v]), (lambda d: [dec(x) for x in d])
    if origin is set:
        enc, dec = codec(args[0])
        return (lambda v: sorted(enc(x) for x in v)), (lambda d: {dec(x) for x in d})
    if origin is tuple:
        return list, tuple
    if origin is typing.Literal:
        return _same, _same
    if tp is np.ndarray:
        return (lambda v: v.tolist()), (lambda d: np.asarray(d, dtype=np.float64))
    if isinstance(tp, type) and issubclass(tp, Enum):
        return (lambda v: v.value), tp
    if dataclasses.is_dataclass(tp):
        return _dataclass_codec(tp)
    if hasattr(tp, "from_state"):  # the stores keep their own format
        return (lambda v: v.to_state()), tp.from_state
    if tp in (int, float, str, bool):
        return _same, tp
    raise TypeError(f"no state conversion for {tp!r}")


Field = tuple[str, type, Encode, Decode, Callable[[], Any] | None]  # name, type, codec, default maker


def _fields(cls: type) -> list[Field]:
    hints = typing.get_type_hints(cls)
    return [(f.name, hints[f.name], *codec(hints[f.name]), _default(f)) for f in dataclasses.fields(cls)]


def _default(f: dataclasses.Field) -> Callable[[], Any] | None:
    if f.default is not dataclasses.MISSING:
        return lambda: f.default
    return None if f.default_factory is dataclasses.MISSING else f.default_factory


def _dataclass_codec(cls: type) -> tuple[Encode, Decode]:
    fields = _fields(cls)
    return (lambda v: _encode_fields(fields, v)), (lambda d: _decode_fields(cls, fields, d))


def _encode_fields(fields: list[Field], obj: Any) -> dict:
    return {name: enc(getattr(obj, name)) for name, _, enc, _, _ in fields}


def _decode_fields(cls: type, fields: list[Field], data: dict) -> Any:
    values = {}
    for name, _, _, dec, default in fields:
        if name in data:
            values[name] = dec(data[name])
        elif default is not None:
            values[name] = default()
        else:
            raise KeyError(f"{cls.__name__} state lacks {name!r}")
    return cls(**values)


FIELDS = _fields(MissionState)
SMALL = [f for f in FIELDS if not hasattr(f[1], "state_json")]
CACHED_JSON = [f[0] for f in FIELDS if hasattr(f[1], "state_json")]  # kept as ready JSON text by their owner


def to_state(mission: MissionState) -> dict:
    return _encode_fields(FIELDS, mission)


def to_state_parts(mission: MissionState) -> tuple[dict, dict[str, str]]:
    """``to_state`` for the file, with the explored set (the bulk of it) as its cached JSON text."""
    return _encode_fields(SMALL, mission), {name: getattr(mission, name).state_json() for name in CACHED_JSON}


def from_state(state: dict) -> MissionState:
    return _decode_fields(MissionState, FIELDS, state)
