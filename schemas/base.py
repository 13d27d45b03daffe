"""Message base class, header, the typed numpy array field and the bounded scalar types."""

from __future__ import annotations

import sys
from dataclasses import dataclass
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PlainValidator

MAX_COORDINATE = 1e6  # m: a site a thousand kilometres across; a bit-flipped exponent lands far beyond
MAX_STAMP = 1e12  # s: past any clock in seconds (Unix time in nanoseconds is refused, as it should be)
MAX_NAME_LENGTH = 256  # frame ids, service, class, counter and topic names
MAX_TEXT_LENGTH = 4096  # a reason or state: one sentence, with room for a long exception message
MAX_ENTRIES = 4096  # counters, timings, config values: a service has a few per topic and per reason
ANY_FINITE = sys.float_info.max  # as ``max_abs``: finite values, of any size

Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE, le=MAX_COORDINATE, allow_inf_nan=False)]
Stamp = Annotated[float, Field(ge=-MAX_STAMP, le=MAX_STAMP, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]
Name = Annotated[str, Field(max_length=MAX_NAME_LENGTH)]
Text = Annotated[str, Field(max_length=MAX_TEXT_LENGTH)]


@dataclass(frozen=True)
class ArraySpec:
    """What an array field accepts: one dtype, a fixed number of dimensions, optional fixed trailing sizes,
    the largest size of each leading dimension and, for coordinates and stamps, the largest magnitude."""

    dtype: str
    ndim: int
    trailing: tuple[int, ...] = ()
    max_leading: tuple[int, ...] = ()
    max_abs: float | None = None  # every value finite and at most this in magnitude

    def check(self, value: Any) -> np.ndarray:
        arr = np.asarray(value)
        if arr.dtype != np.dtype(self.dtype):
            if arr.size == 0 or np.can_cast(arr.dtype, self.dtype, casting="same_kind"):
                arr = arr.astype(self.dtype)
            else:
                raise ValueError(f"expected dtype {self.dtype}, got {arr.dtype}")
        if arr.ndim != self.ndim:
            if arr.size == 0:
                arr = arr.reshape((0,) + self.trailing if self.trailing else (0,) * self.ndim)
            else:
                raise ValueError(f"expected {self.ndim} dimensions, got shape {arr.shape}")
        if self.trailing and arr.shape[arr.ndim - len(self.trailing) :] != self.trailing:
            raise ValueError(f"expected trailing shape {self.trailing}, got {arr.shape}")
        if any(n > most for n, most in zip(arr.shape, self.max_leading, strict=False)):
            limit = " x ".join(map(str, self.max_leading))
            raise ValueError(f"shape {arr.shape} is over the size limit of {limit}")
        if self.max_abs is not None and arr.size:
            peak = np.abs(arr).max()  # NaN if any value is NaN, and NaN fails the comparison
            if not peak <= self.max_abs:
                raise ValueError(f"values must be finite and within +-{self.max_abs:g}, one is {peak:g}")
        return np.ascontiguousarray(arr)


def Array(
    dtype: str, ndim: int, *trailing: int, max_len: int | tuple[int, ...], max_abs: float | None = None
) -> Any:
    """An ndarray field with a fixed dtype and rank, e.g. ``Array("float32", 2, 3, max_len=1000)`` for at most
    1000 x 3 points; ``max_len`` is a tuple for several leading dimensions (an image's height and width)."""
    leading = max_len if isinstance(max_len, tuple) else (max_len,)
    if len(leading) != ndim - len(trailing):
        raise TypeError(f"max_len needs one limit per leading dimension, got {leading} for {ndim - len(trailing)}")
    spec = ArraySpec(dtype, ndim, tuple(trailing), leading, max_abs)
    return Annotated[np.ndarray, PlainValidator(spec.check), spec]


def array_spec(field_info: Any) -> ArraySpec | None:
    return next((m for m in field_info.metadata if isinstance(m, ArraySpec)), None)


class Header(BaseModel):
    """Stamp in the source's clock (seconds), frame, sequence number; schema name and version travel in the codec."""

    model_config = ConfigDict(frozen=True)

    stamp: Stamp = 0.0
    frame_id: Name = "world"
    seq: int = Field(default=0, ge=0)


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=a.dtype.kind == "f")
    if isinstance(a, list | tuple) and isinstance(b, list | tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, BaseModel) and isinstance(b, BaseModel):  # field by field, so a nested NaN equals itself
        return type(a) is type(b) and all(_equal(getattr(a, k), getattr(b, k)) for k in type(a).model_fields)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, float) and isinstance(b, float) and a != a and b != b:
        return True
    return a == b


class Message(BaseModel):
    """Every message on the bus: a header, a schema name and a version checked on decode."""

    model_config = ConfigDict(arbitrary_types_allowed=True, extra="forbid")

    SCHEMA: ClassVar[str] = ""
    VERSION: ClassVar[int] = 1

    header: Header = Field(default_factory=Header)

    def __eq__(self, other: object) -> bool:
        if type(self) is not type(other):
            return NotImplemented
        return all(_equal(getattr(self, k), getattr(other, k)) for k in type(self).model_fields)

    __hash__ = None  # type: ignore[assignment]

    @property
    def stamp(self) -> float:
        return self.header.stamp
