"""Message base class, header and the typed numpy array field."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any, ClassVar

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, PlainValidator


@dataclass(frozen=True)
class ArraySpec:
    """What an array field accepts: one dtype, a fixed number of dimensions, optional fixed trailing sizes."""

    dtype: str
    ndim: int
    trailing: tuple[int, ...] = ()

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
        return np.ascontiguousarray(arr)


def Array(dtype: str, ndim: int, *trailing: int) -> Any:
    """An ndarray field with a fixed dtype and rank, e.g. ``Array("float32", 2, 3)`` for N x 3 points."""
    spec = ArraySpec(dtype, ndim, tuple(trailing))
    return Annotated[np.ndarray, PlainValidator(spec.check), spec]


def array_spec(field_info: Any) -> ArraySpec | None:
    return next((m for m in field_info.metadata if isinstance(m, ArraySpec)), None)


class Header(BaseModel):
    """Stamp in the source's clock (seconds), frame, sequence number; schema name and version travel in the codec."""

    model_config = ConfigDict(frozen=True)

    stamp: float = 0.0
    frame_id: str = "world"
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
