"""Values read back from a state file, checked as a message's are: type, shape, finiteness, bounds.

Each check returns the value as the mission holds it or raises CorruptState; the caller adds which
field it was.
"""

from __future__ import annotations

from reprlib import repr as show
from typing import Any

import numpy as np

from schemas.base import MAX_COORDINATE, MAX_STAMP
from services.supervisor.errors import CorruptState

MAX_INT = 2**63 - 1  # ids and counts travel as int64


def is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def number(value: Any) -> float:
    if not is_number(value):
        raise CorruptState(f"{show(value)} is not a number")
    if not abs(value) <= MAX_STAMP:  # NaN compares false; no float made of a huge int
        raise CorruptState(f"{show(value)} is not a finite number within {MAX_STAMP:g}")
    return float(value)


def positive(value: Any) -> float:
    x = number(value)
    if x <= 0:
        raise CorruptState(f"{show(value)} is not positive")
    return x


def length(value: Any) -> float:
    """A distance or a size, in metres."""
    x = number(value)
    if not 0 <= x <= MAX_COORDINATE:
        raise CorruptState(f"{show(value)} is not a length in [0, {MAX_COORDINATE:g}] m")
    return x


def integer(value: Any) -> int:
    """An id or a count: ids are int64 on the wire."""
    if isinstance(value, bool) or not isinstance(value, int) or not -MAX_INT - 1 <= value <= MAX_INT:
        raise CorruptState(f"{show(value)} is not a 64-bit integer")
    return value


def index(value: Any, size: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < size:
        raise CorruptState(f"{show(value)} is not an index below {size}")
    return value


def exactly(tp: type, value: Any) -> Any:
    if type(value) is not tp:
        raise CorruptState(f"{show(value)} is not a {tp.__name__}")
    return value


def items(value: Any) -> list:
    return exactly(list, value)


def point(value: Any) -> tuple[float, float, float]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise CorruptState(f"{show(value)} is not a point [x, y, z]")
    if not all(is_number(v) and abs(v) <= MAX_COORDINATE for v in value):  # NaN compares false
        raise CorruptState(f"{show(value)} is not a point within {MAX_COORDINATE:g} m")
    x, y, z = (float(v) for v in value)
    return x, y, z


def points(value: Any) -> np.ndarray:
    """Rows of x, y, z as float64."""
    rows = _rows(value, "iuf").astype(np.float64)
    bad = ~(np.abs(rows) <= MAX_COORDINATE).all(axis=1)  # NaN compares false
    if bad.any():
        raise CorruptState(f"{show(rows[bad][0].tolist())} is not a point within {MAX_COORDINATE:g} m")
    return rows


def voxels(value: Any) -> np.ndarray:
    """Rows of integer voxel indices as int64."""
    return _rows(value, "i").astype(np.int64)


def _rows(value: Any, kinds: str) -> np.ndarray:
    items(value)
    try:
        rows = np.array(value)
    except (ValueError, TypeError, OverflowError) as e:  # ragged, or an integer beyond int64
        raise CorruptState(f"not rows of 3 numbers: {e}") from e
    if len(value) == 0:
        return rows.reshape(0, 3)
    if rows.dtype.kind not in kinds or rows.shape != (len(value), 3):
        raise CorruptState(f"not rows of 3 numbers: {rows.dtype} array of shape {rows.shape}")
    return rows
