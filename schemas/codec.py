"""Wire format: magic, a small JSON metadata block (fields, array descriptors), then raw array bytes.

Arrays never go through JSON: each is described by dtype, shape, offset and length, and read back
with ``numpy.frombuffer``. Decoding checks the schema name and version, each array's descriptor
against the buffer and against the model's declared dtype and rank, and raises ``DecodeError``.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from pydantic import BaseModel, ValidationError

from schemas.base import Message

MAGIC = b"SGE1"
_PREFIX = struct.Struct("<4sI")
_ALLOWED_DTYPES = {"uint8", "uint16", "int32", "int64", "float32", "float64", "bool"}
M = TypeVar("M", bound=Message)
B = TypeVar("B")


class DecodeError(ValueError):
    """The bytes are not a valid message of the expected schema."""


ARRAY, ESCAPED = "__nd__", "__esc__"  # {ARRAY: i} is array i; {ESCAPED: d} a dict d that looks like a marker


def _flatten(value: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(value, np.ndarray):
        arrays.append(value)
        return {ARRAY: len(arrays) - 1}
    if isinstance(value, BaseModel):
        return {k: _flatten(getattr(value, k), arrays) for k in type(value).model_fields}
    if isinstance(value, dict):
        flat = {k: _flatten(v, arrays) for k, v in value.items()}
        return {ESCAPED: flat} if flat.keys() in ({ARRAY}, {ESCAPED}) else flat
    if isinstance(value, list | tuple):
        return [_flatten(v, arrays) for v in value]
    return value


def _parts(msg: Message) -> tuple[bytes, list[np.ndarray]]:
    """The prefix + metadata block and the contiguous arrays that follow it on the wire."""
    arrays: list[np.ndarray] = []
    fields = _flatten(msg, arrays)
    descriptors, offset = [], 0
    for a in arrays:
        descriptors.append([a.dtype.name, list(a.shape), offset, a.nbytes])
        offset += a.nbytes
    meta = json.dumps(
        {"schema": msg.SCHEMA, "version": msg.VERSION, "fields": fields, "arrays": descriptors},
        separators=(",", ":"),
        allow_nan=True,
    ).encode()
    return _PREFIX.pack(MAGIC, len(meta)) + meta, [np.ascontiguousarray(a) for a in arrays]


def encode(msg: Message) -> bytes:
    head, arrays = _parts(msg)
    return b"".join([head, *(a.data for a in arrays)])


def encode_into(msg: Message, alloc: Callable[[int], B]) -> B:
    """Write ``encode(msg)`` into ``alloc(size)``, a buffer taking ``buffer[a:b] = bytes``, and return it.

    Saves the joined copy when the buffer is the transport's own (a zenoh ``ZShmMut``); that type
    only accepts ``bytes`` slices, so each array goes in as ``tobytes()``.
    """
    head, arrays = _parts(msg)
    buffer = alloc(len(head) + sum(a.nbytes for a in arrays))
    buffer[: len(head)] = head
    offset = len(head)
    for a in arrays:
        buffer[offset : offset + a.nbytes] = a.tobytes()
        offset += a.nbytes
    return buffer


def _read_arrays(descriptors: Any, body: memoryview) -> list[np.ndarray]:
    if not isinstance(descriptors, list):
        raise DecodeError("array table is not a list")
    out = []
    for d in descriptors:
        try:
            dtype, shape, offset, nbytes = d
        except (TypeError, ValueError) as e:
            raise DecodeError(f"bad array descriptor {d!r}") from e
        if not isinstance(dtype, str) or dtype not in _ALLOWED_DTYPES:
            raise DecodeError(f"array dtype {dtype!r} not allowed")
        if not isinstance(shape, list) or not all(type(v) is int for v in [*shape, offset, nbytes]):
            raise DecodeError(f"bad array descriptor {d!r}: shape, offset and length must be integers")
        shape = tuple(shape)
        if any(s < 0 for s in shape) or offset < 0:
            raise DecodeError(f"negative shape or offset in {d!r}")
        expected = math.prod(shape) * np.dtype(dtype).itemsize  # Python ints: no overflow
        if expected != nbytes:
            raise DecodeError(f"array {shape} {dtype} needs {expected} bytes, descriptor says {nbytes}")
        if offset + nbytes > len(body):
            raise DecodeError(f"array at {offset}+{nbytes} runs past the {len(body)}-byte payload")
        out.append(np.frombuffer(body, dtype=dtype, count=math.prod(shape), offset=offset).reshape(shape))
    return out


def _unflatten(value: Any, arrays: list[np.ndarray]) -> Any:
    if isinstance(value, dict):
        if value.keys() == {ARRAY}:
            i = value[ARRAY]
            if type(i) is not int or not 0 <= i < len(arrays):
                raise DecodeError(f"array reference {i!r} out of range")
            return arrays[i]
        if value.keys() == {ESCAPED} and isinstance(value[ESCAPED], dict):
            value = value[ESCAPED]
        return {k: _unflatten(v, arrays) for k, v in value.items()}
    if isinstance(value, list):
        return [_unflatten(v, arrays) for v in value]
    return value


def peek_schema(data: bytes) -> tuple[str, int]:
    """Schema name and version without decoding the arrays."""
    meta = _meta(memoryview(data))[0]
    return meta.get("schema", ""), meta.get("version", -1)


def _meta(view: memoryview) -> tuple[dict, memoryview]:
    if len(view) < _PREFIX.size:
        raise DecodeError(f"{len(view)} bytes is shorter than the header")
    magic, meta_len = _PREFIX.unpack_from(view)
    if magic != MAGIC:
        raise DecodeError(f"bad magic {bytes(magic)!r}")
    end = _PREFIX.size + meta_len
    if end > len(view):
        raise DecodeError(f"metadata of {meta_len} bytes runs past the payload")
    try:
        meta = json.loads(bytes(view[_PREFIX.size : end]))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise DecodeError(f"metadata is not valid JSON: {e}") from e
    if not isinstance(meta, dict):
        raise DecodeError("metadata is not an object")
    return meta, view[end:]


def decode(data: bytes | bytearray | memoryview, model: type[M]) -> M:
    meta, body = _meta(memoryview(data))
    if meta.get("schema") != model.SCHEMA:
        raise DecodeError(f"expected schema {model.SCHEMA}, got {meta.get('schema')!r}")
    if meta.get("version") != model.VERSION:
        raise DecodeError(f"{model.SCHEMA}: expected version {model.VERSION}, got {meta.get('version')!r}")
    arrays = _read_arrays(meta.get("arrays", []), body)
    fields = _unflatten(meta.get("fields"), arrays)
    if not isinstance(fields, dict):
        raise DecodeError("fields are not an object")
    try:
        return model.model_validate(fields)
    except ValidationError as e:
        raise DecodeError(f"{model.SCHEMA}: {e.error_count()} invalid field(s): {e.errors()[0]['msg']}") from e
