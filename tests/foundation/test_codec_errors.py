"""Malformed, truncated, mislabelled or corrupted bytes give ``DecodeError`` for every schema, never another error."""

import json
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from schemas import DecodeError, decode, encode
from schemas.codec import MAGIC
from schemas.keys import TOPICS

from .messages import example, json_values

MODELS = sorted({t.model for t in TOPICS}, key=lambda m: m.SCHEMA)
PREFIX = struct.Struct("<4sI")


def split(data: bytes) -> tuple[dict, bytes]:
    _, n = PREFIX.unpack_from(data)
    return json.loads(data[PREFIX.size : PREFIX.size + n]), data[PREFIX.size + n :]


ARRAY_MODELS = [m for m in MODELS if split(encode(example(m)))[0]["arrays"]]


def join(meta: dict, body: bytes) -> bytes:
    raw = json.dumps(meta).encode()
    return PREFIX.pack(MAGIC, len(raw)) + raw + body


def rewritten(model, change) -> bytes:
    meta, body = split(encode(example(model)))
    change(meta)
    return join(meta, body)


def assert_rejected(data: bytes, model) -> None:
    with pytest.raises(DecodeError):
        decode(data, model)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.SCHEMA)
def test_every_truncation_is_rejected(model):
    data = encode(example(model))
    for n in range(len(data)):
        assert_rejected(data[:n], model)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.SCHEMA)
def test_other_version_is_rejected(model):
    for version in (model.VERSION + 1, model.VERSION - 1, str(model.VERSION), None):
        assert_rejected(rewritten(model, lambda m, v=version: m.update(version=v)), model)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.SCHEMA)
def test_other_schema_is_rejected(model):
    data = encode(example(model))
    for other in MODELS:
        if other is not model:
            assert_rejected(data, other)
    assert_rejected(rewritten(model, lambda m: m.update(schema=model.SCHEMA + "X")), model)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.SCHEMA)
def test_bad_magic_and_missing_metadata(model):
    data = encode(example(model))
    assert_rejected(b"XXXX" + data[4:], model)
    assert_rejected(PREFIX.pack(MAGIC, 2**31) + data[8:], model)
    assert_rejected(PREFIX.pack(MAGIC, 3) + b"{{{", model)
    assert_rejected(PREFIX.pack(MAGIC, 2) + b"[]", model)
    assert_rejected(PREFIX.pack(MAGIC, 2) + b"\xff\xfe", model)


def corrupt_first_array(field: str, value):
    def change(meta: dict) -> None:
        i = {"dtype": 0, "shape": 1, "offset": 2, "nbytes": 3}[field]
        meta["arrays"][0][i] = value

    return change


DESCRIPTOR_CORRUPTIONS = [
    ("shape", [10**6, 3]),
    ("shape", [-1, 3]),
    ("shape", [2**62, 2**62]),
    ("shape", "abc"),
    ("shape", 7),
    ("nbytes", 10**9),
    ("nbytes", -8),
    ("nbytes", "12"),
    ("offset", 10**9),
    ("offset", -1),
    ("offset", 1.5),
    ("offset", "0"),
    ("offset", None),
    ("dtype", "object"),
    ("dtype", "complex128"),
    ("dtype", "<U8"),
    ("dtype", ["uint8"]),
    ("dtype", None),
]


@pytest.mark.parametrize("model", ARRAY_MODELS, ids=lambda m: m.SCHEMA)
@pytest.mark.parametrize("field,value", DESCRIPTOR_CORRUPTIONS, ids=str)
def test_corrupted_array_descriptor_is_rejected(model, field, value):
    assert_rejected(rewritten(model, corrupt_first_array(field, value)), model)


@pytest.mark.parametrize("model", ARRAY_MODELS, ids=lambda m: m.SCHEMA)
def test_array_table_and_references_are_checked(model):
    assert_rejected(rewritten(model, lambda m: m.update(arrays={"a": 1})), model)
    assert_rejected(rewritten(model, lambda m: m.update(arrays=[[1, 2]])), model)
    assert_rejected(rewritten(model, lambda m: m.update(arrays=[])), model)
    assert_rejected(rewritten(model, lambda m: m["arrays"][0].__setitem__(0, "float64" if m["arrays"][0][0] != "float64" else "uint8")), model)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.SCHEMA)
@settings(max_examples=30, deadline=None)
@given(garbage=st.binary(max_size=256))
def test_garbage_bytes_are_rejected(model, garbage):
    assert_rejected(garbage, model)
    assert_rejected(MAGIC + garbage, model)


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.SCHEMA)
@settings(max_examples=30, deadline=None)
@given(fields=json_values, arrays=json_values, body=st.binary(max_size=64))
def test_well_formed_metadata_with_nonsense_content_only_raises_decode_error(model, fields, arrays, body):
    data = join({"schema": model.SCHEMA, "version": model.VERSION, "fields": fields, "arrays": arrays}, body)
    try:
        assert isinstance(decode(data, model), model)
    except DecodeError:
        pass
