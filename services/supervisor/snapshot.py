"""A ``MissionState`` as plain JSON-able data and back, field by field from the declared types.

A new field of ``MissionState`` (or of the goals in it) is saved and restored without a change here,
as long as its type is one of those ``codec`` knows. A field missing from a file restores to its
default, so a file written before the field existed still loads.

Restoring checks every value against its declared type (``checks``: finite numbers, points within
bounds, 64-bit integers) and the mission against what the core takes for granted; anything
else raises CorruptState naming the field, so a damaged file cannot crash the first message.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable
from enum import Enum
from typing import Any

import numpy as np

from services.supervisor import checks
from services.supervisor.errors import CorruptState
from services.supervisor.goals import Point
from services.supervisor.mission import MissionState
from services.supervisor.policy import State

Encode = Callable[[Any], Any]
Decode = Callable[[Any], Any]


def _same(value: Any) -> Any:
    return value


def codec(tp: Any) -> tuple[Encode, Decode]:
    """To plain data and back, for a declared type; the way back checks what it is given."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        (inner,) = (a for a in args if a is not type(None))  # only ``X | None``
        enc, dec = codec(inner)
        return (lambda v: None if v is None else enc(v)), (lambda d: None if d is None else dec(d))
    if origin is list:
        enc, dec = codec(args[0])
        return (lambda v: [enc(x) for x in v]), (lambda d: [dec(x) for x in checks.items(d)])
    if origin is set:
        enc, dec = codec(args[0])
        return (lambda v: sorted(enc(x) for x in v)), (lambda d: {dec(x) for x in checks.items(d)})
    if tp == Point:
        return list, checks.point
    if origin is typing.Literal:
        return _same, lambda d: _one_of(args, d)
    if tp is np.ndarray:  # the robot's position, the one array field
        return (lambda v: v.tolist()), (lambda d: np.asarray(checks.point(d), dtype=np.float64))
    if isinstance(tp, type) and issubclass(tp, Enum):
        return (lambda v: v.value), tp
    if dataclasses.is_dataclass(tp):
        return _dataclass_codec(tp)
    if hasattr(tp, "from_state"):  # the stores keep their own format
        return (lambda v: v.to_state()), tp.from_state
    if tp is int:
        return _same, checks.integer
    if tp is float:
        return _same, checks.number
    if tp in (str, bool):
        return _same, lambda d: checks.exactly(tp, d)
    raise TypeError(f"no state conversion for {tp!r}")


def _one_of(allowed: tuple, value: Any) -> Any:
    if value not in allowed:
        raise CorruptState(f"{checks.show(value)} is not one of {allowed}")
    return value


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


def _decode_fields(cls: type, fields: list[Field], data: Any) -> Any:
    if not isinstance(data, dict):
        raise CorruptState(f"{cls.__name__} state is not an object")
    values = {}
    for name, _, _, dec, default in fields:
        if name in data:
            values[name] = _decode_field(name, dec, data[name])
        elif default is not None:
            values[name] = default()
        else:
            raise CorruptState(f"{cls.__name__} state lacks {name!r}")
    return cls(**values)


def _decode_field(name: str, dec: Decode, value: Any) -> Any:
    try:
        return dec(value)
    except CorruptState as e:
        raise CorruptState(f"{name}: {e}") from e
    except (KeyError, IndexError, TypeError, ValueError) as e:  # a store's format broken deeper down
        raise CorruptState(f"{name}: {type(e).__name__}: {e}") from e


FIELDS = _fields(MissionState)
SMALL = [f for f in FIELDS if not hasattr(f[1], "state_json")]
CACHED_JSON = [f[0] for f in FIELDS if hasattr(f[1], "state_json")]  # kept as ready JSON text by their owner


def to_state(mission: MissionState) -> dict:
    return _encode_fields(FIELDS, mission)


def to_state_parts(mission: MissionState) -> tuple[dict, dict[str, str]]:
    """``to_state`` for the file, with the explored set (the bulk of it) as its cached JSON text."""
    return _encode_fields(SMALL, mission), {name: getattr(mission, name).state_json() for name in CACHED_JSON}


def from_state(state: dict) -> MissionState:
    """The mission a state file holds; CorruptState when it holds something no mission saves."""
    mission = _decode_fields(MissionState, FIELDS, state)
    _check_consistent(mission)
    _check_messages(mission)
    return mission


DRIVING = (State.NAVIGATING, State.RELOCATING, State.LOOKING, State.REVISITING)


def _check_consistent(m: MissionState) -> None:
    """What the core takes for granted: a goal while driving, a target while driving to a waypoint, a
    time waiting since while waiting, a robot position once there is a goal or a heading; and counts
    that never go below zero."""
    counts = {name: getattr(m, name) for name in ("looks", "goal_counter", "visited", "failed", "relocations")}
    if min(counts.values()) < 0:
        raise CorruptState(f"a negative count in {counts}")
    if m.state in DRIVING and m.active is None:
        raise CorruptState(f"state {m.state} without an active goal")
    if m.state in (State.NAVIGATING, State.RELOCATING) and m.target is None:
        raise CorruptState(f"state {m.state} without a target waypoint")
    if m.state is State.WAITING and m.waiting_since is None:
        raise CorruptState("state waiting without the time it started")
    if (m.active is not None or m.heading is not None) and m.robot is None:
        raise CorruptState("a goal or heading without a robot position")


def _check_messages(m: MissionState) -> None:
    """A restart announces these at once: each must be a valid message."""
    try:
        m.taboo.message(m.now)
        m.graph.message(m.now)
        m.explored.full_update(m.now)
        m.progress()
        if m.active is not None:
            m.goal_message()
    except ValueError as e:  # pydantic's validation errors among them
        raise CorruptState(f"it makes an invalid message: {e}") from e
