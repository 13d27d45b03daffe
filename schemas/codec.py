"""Wire format: magic, a small JSON metadata block (fields, array descriptors), then raw array bytes.

Arrays never go through JSON: each is described by dtype, shape, offset and length, and read back
with ``numpy.frombuffer``. Decoding checks the schema name and version, the metadata's size, nesting
and integers, each array's descriptor against the buffer and against the model's declared dtype, rank
and limits, and raises ``DecodeError``, never anything else.
"""

from __future__ import annotations

import json
import math
import reprlib
import struct
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from pydantic import BaseModel, ValidationError

from schemas.base import Message

MAGIC = b"SGE1"
_PREFIX = struct.Struct("<4sI")
_ALLOWED_DTYPES = {"uint8", "uint16", "int32", "int64", "float32", "float64", "bool"}
MAX_METADATA_BYTES = 1 << 20  # the JSON block (fields, array table); arrays travel outside it
MAX_METADATA_DEPTH = 32  # nested objects and lists: the deepest schema (a config update's values) is a few deep
MAX_ARRAYS = 16  # per message: a schema has at most three array fields
MAX_ARRAY_RANK = 8  # the schemas' arrays have at most three dimensions; numpy fails past 64
MAX_ARRAY_BYTES = 1 << 30  # one array: several times the largest any schema allows (an RGB debug image)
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
    if len(descriptors) > MAX_ARRAYS:
        raise DecodeError(f"array table of {len(descriptors)} arrays, more than the {MAX_ARRAYS} allowed")
    out = []
    for d in descriptors:
        try:
            dtype, shape, offset, nbytes = d
        except (TypeError, ValueError) as e:
            raise DecodeError(f"bad array descriptor {reprlib.repr(d)}") from e
        if not isinstance(dtype, str) or dtype not in _ALLOWED_DTYPES:
            raise DecodeError(f"array dtype {reprlib.repr(dtype)} not allowed")
        if not isinstance(shape, list) or not all(type(v) is int for v in [*shape, offset, nbytes]):
            raise DecodeError(f"bad array descriptor {reprlib.repr(d)}: shape, offset and length must be integers")
        if len(shape) > MAX_ARRAY_RANK:
            raise DecodeError(f"array of {len(shape)} dimensions, more than the {MAX_ARRAY_RANK} allowed")
        shape = tuple(shape)
        if any(s < 0 for s in shape) or offset < 0:
            raise DecodeError(f"negative shape or offset in {reprlib.repr(d)}")
        itemsize = np.dtype(dtype).itemsize
        # numpy refuses an oversized shape even when empty: count an empty dimension as one
        if math.prod(max(s, 1) for s in shape) * itemsize > MAX_ARRAY_BYTES:
            raise DecodeError(f"array {reprlib.repr(shape)} {dtype} is over the {MAX_ARRAY_BYTES}-byte limit")
        expected = math.prod(shape) * itemsize
        if expected != nbytes:
            raise DecodeError(f"array {shape} {dtype} needs {expected} bytes, descriptor says {nbytes}")
        if offset + nbytes > len(body):
            raise DecodeError(f"array at {offset}+{nbytes} runs past the {len(body)}-byte payload")
        out.append(np.frombuffer(body, dtype=dtype, count=math.prod(shape), offset=offset).reshape(shape))
    return out


def _unflatten(value: Any, arrays: list[np.ndarray], used: set[int]) -> Any:
    """The fields with their array references resolved; each array may be referenced once."""
    if isinstance(value, dict):
        if value.keys() == {ARRAY}:
            i = value[ARRAY]
            if type(i) is not int or not 0 <= i < len(arrays):
                raise DecodeError(f"array reference {reprlib.repr(i)} out of range")
            if i in used:
                raise DecodeError(f"array {i} is referenced twice")
            used.add(i)
            return arrays[i]
        if value.keys() == {ESCAPED} and isinstance(value[ESCAPED], dict):
            value = value[ESCAPED]
        return {k: _unflatten(v, arrays, used) for k, v in value.items()}
    if isinstance(value, list):
        return [_unflatten(v, arrays, used) for v in value]
    return value


def peek_schema(data: bytes) -> tuple[str, int]:
    """Schema name and version without decoding the arrays."""
    meta = _meta(memoryview(data))[0]
    return meta.get("schema", ""), meta.get("version", -1)


def _check_tree(value: Any, depth: int = 0) -> None:
    """Nesting within bounds (decoding and validation recurse), integers of 64 bits (numpy and the solvers
    take nothing wider) and strings that are valid Unicode."""
    if depth > MAX_METADATA_DEPTH:
        raise DecodeError(f"metadata nested deeper than {MAX_METADATA_DEPTH} levels")
    if isinstance(value, str):
        _check_text(value)
    elif type(value) is int and not -(2**63) <= value < 2**63:
        raise DecodeError(f"integer {reprlib.repr(value)} is outside the 64-bit range")
    elif isinstance(value, dict):
        for k, v in value.items():
            _check_text(k)
            _check_tree(v, depth + 1)
    elif isinstance(value, list):
        for v in value:
            _check_tree(v, depth + 1)


def _check_text(text: str) -> None:
    if not text.isascii():
        try:
            text.encode("utf-8")
        except UnicodeEncodeError as e:  # a lone surrogate parses, then fails any log line or file write
            raise DecodeError(f"string {reprlib.repr(text)} is not valid Unicode") from e


def _meta(view: memoryview) -> tuple[dict, memoryview]:
    if len(view) < _PREFIX.size:
        raise DecodeError(f"{len(view)} bytes is shorter than the header")
    magic, meta_len = _PREFIX.unpack_from(view)
    if magic != MAGIC:
        raise DecodeError(f"bad magic {bytes(magic)!r}")
    if meta_len > MAX_METADATA_BYTES:
        raise DecodeError(f"metadata of {meta_len} bytes, more than the {MAX_METADATA_BYTES} allowed")
    end = _PREFIX.size + meta_len
    if end > len(view):
        raise DecodeError(f"metadata of {meta_len} bytes runs past the payload")
    try:
        meta = json.loads(bytes(view[_PREFIX.size : end]).decode("utf-8"))
    except RecursionError as e:
        raise DecodeError(f"metadata nested deeper than {MAX_METADATA_DEPTH} levels") from e
    except ValueError as e:  # not UTF-8, not JSON, an integer of thousands of digits
        raise DecodeError(f"metadata is not valid JSON: {e}") from e
    if not isinstance(meta, dict):
        raise DecodeError("metadata is not an object")
    _check_tree(meta)
    return meta, view[end:]


def decode(data: bytes | bytearray | memoryview, model: type[M]) -> M:
    """The message in ``data``, or ``DecodeError``: never another exception, whatever the bytes."""
    try:
        return _decode(memoryview(data).cast("B"), model)
    except DecodeError:
        raise
    except (RecursionError, ValueError, TypeError, OverflowError, MemoryError) as e:  # past the checks above
        raise DecodeError(f"{model.SCHEMA}: undecodable ({type(e).__name__}: {reprlib.repr(str(e))})") from e


def _decode(view: memoryview, model: type[M]) -> M:
    meta, body = _meta(view)
    if meta.get("schema") != model.SCHEMA:
        raise DecodeError(f"expected schema {model.SCHEMA}, got {reprlib.repr(meta.get('schema'))}")
    version = meta.get("version")
    if type(version) is not int or version != model.VERSION:  # not True, which equals 1
        raise DecodeError(f"{model.SCHEMA}: expected version {model.VERSION}, got {reprlib.repr(version)}")
    arrays = _read_arrays(meta.get("arrays", []), body)
    used: set[int] = set()
    fields = _unflatten(meta.get("fields"), arrays, used)
    if not isinstance(fields, dict):
        raise DecodeError("fields are not an object")
    if len(used) != len(arrays):
        raise DecodeError(f"the array table lists {len(arrays)} arrays, the fields use {len(used)}")
    try:
        return model.model_validate(fields)
    except ValidationError as e:
        first = e.errors(include_url=False)[0]
        where = ".".join(map(str, first["loc"])) or "message"
        raise DecodeError(
            f"{model.SCHEMA}: {e.error_count()} invalid field(s), first {reprlib.repr(where)}: {first['msg']}"
        ) from e
