"""Seeded mutations of a valid wire message: what a fuzzer puts on a key.

``mutate(rng, valid, others)`` takes one encoded message and returns one damaged copy and the name of
the mutation; some stay decodable (a flipped bit in an array, garbage after the arrays, NaN where the
schema allows it), and the caller asks ``schemas.codec.decode`` which.
"""

from __future__ import annotations

import json
import math
import random
import struct

import numpy as np

from schemas.codec import _PREFIX, MAGIC

FLOAT_DTYPES = {"float32": np.float32, "float64": np.float64}
SPECIALS = (np.nan, np.inf, -np.inf)


def split(data: bytes) -> tuple[dict, bytes]:
    """A valid encoding's metadata (parsed) and its array bytes."""
    _, meta_len = _PREFIX.unpack_from(data)
    end = _PREFIX.size + meta_len
    return json.loads(data[_PREFIX.size : end]), data[end:]


def join(meta: dict, body: bytes) -> bytes:
    text = json.dumps(meta, separators=(",", ":"), allow_nan=True).encode()
    return _PREFIX.pack(MAGIC, len(text)) + text + body


def _leaves(value, path=()):
    """(path, value) of every scalar in the fields, arrays' markers excluded."""
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _leaves(v, (*path, i))
    else:
        yield path, value


def _set(tree, path, value):
    for k in path[:-1]:
        tree = tree[k]
    tree[path[-1]] = value


def bit_flips(rng, data, _others):
    out = bytearray(data)
    for i in rng.integers(0, len(out) * 8, size=rng.integers(1, 9)):
        out[i // 8] ^= 1 << (i % 8)
    return bytes(out)


def truncation(rng, data, _others):
    return data[: rng.integers(0, len(data))]


def garbage_tail(rng, data, _others):
    return data + rng.bytes(int(rng.integers(1, 4096)))


def nan_inf(rng, data, _others):
    """NaN or ±inf in a float array's bytes, else in a float field of the metadata."""
    meta, body = split(data)
    floats = [d for d in meta["arrays"] if d[0] in FLOAT_DTYPES and d[3] > 0]
    if floats:
        dtype, _, offset, nbytes = floats[rng.integers(len(floats))]
        out = bytearray(body)
        view = np.frombuffer(out, dtype=FLOAT_DTYPES[dtype], count=nbytes // np.dtype(dtype).itemsize, offset=offset)
        n = int(rng.integers(1, view.size + 1))
        view[rng.choice(view.size, size=n, replace=False)] = rng.choice(SPECIALS, size=n)
        return join(meta, bytes(out))
    leaves = [p for p, v in _leaves(meta["fields"]) if type(v) in (float, int) and p]
    if leaves:
        _set(meta["fields"], leaves[rng.integers(len(leaves))], float(rng.choice(SPECIALS)))
    return join(meta, body)


def huge_shape(rng, data, _others):
    meta, body = split(data)
    huge = [int(v) for v in rng.choice([2**31, 2**40, 2**62, 10**6, -1], size=3)]
    if meta["arrays"]:
        d = meta["arrays"][rng.integers(len(meta["arrays"]))]
        d[1] = huge[: max(1, len(d[1]))]
        if rng.random() < 0.5:
            d[3] = math.prod(max(s, 1) for s in d[1]) * 4  # a length that agrees with the shape
    else:
        meta["arrays"].append(["float64", huge, 0, 8])
    return join(meta, body)


def deep_nesting(rng, data, _others):
    """A field replaced by lists or objects nested past the codec's limit (or far past Python's stack)."""
    meta, body = split(data)
    depth = int(rng.choice([33, 40, 200, 5000, 100_000]))
    if rng.random() < 0.5:
        text = "[" * depth + "]" * depth
    else:
        text = '{"a":' * depth + "0" + "}" * depth
    fields = json.dumps(meta["fields"], separators=(",", ":"), allow_nan=True)
    leaves = [p for p, _ in _leaves(meta["fields"]) if p]
    if not leaves:
        fields = text
    else:
        marker = "__deep__"
        _set(meta["fields"], leaves[rng.integers(len(leaves))], marker)
        fields = json.dumps(meta["fields"], separators=(",", ":"), allow_nan=True).replace(f'"{marker}"', text, 1)
    meta_text = json.dumps({**meta, "fields": None}, separators=(",", ":"), allow_nan=True).replace(
        '"fields":null', f'"fields":{fields}')
    encoded = meta_text.encode()
    return _PREFIX.pack(MAGIC, len(encoded)) + encoded + body


def wrong_schema(rng, data, others):
    """Another schema's name on this message, or another schema's whole valid message."""
    if rng.random() < 0.5:
        return others[rng.integers(len(others))]
    meta, body = split(data)
    meta["schema"] = ["sge/nope", "", None, 7, split(others[rng.integers(len(others))])[0]["schema"]][rng.integers(5)]
    return join(meta, body)


def wrong_version(rng, data, _others):
    meta, body = split(data)
    meta["version"] = [0, 2, True, "1", None, 2**70][rng.integers(6)]
    return join(meta, body)


def bad_header(rng, data, _others):
    """The magic or the metadata length wrong."""
    out = bytearray(data)
    if rng.random() < 0.5:
        out[:4] = rng.bytes(4)
    else:
        struct.pack_into("<I", out, 4, int(rng.choice([0, len(data), 2**20 + 1, 2**32 - 1])))
    return bytes(out)


def empty(_rng, _data, _others):
    return b""


MUTATIONS = (bit_flips, truncation, garbage_tail, nan_inf, huge_shape, deep_nesting, wrong_schema, wrong_version,
             bad_header, empty)


def mutate(rng: np.random.Generator, valid: bytes, others: list[bytes]) -> tuple[str, bytes]:
    """One mutation of ``valid`` (``others``: valid messages of other schemas)."""
    mutation = MUTATIONS[rng.integers(len(MUTATIONS))]
    return mutation.__name__, mutation(rng, valid, others)


def damaged_copies(good: bytes, seed: int, truncations: int, flips: int) -> list[bytes]:
    """A saved file cut at ``truncations`` even points and with ``flips`` single bits flipped (seeded)."""
    rng = random.Random(seed)
    damages = [good[:n] for n in range(0, len(good), max(1, len(good) // truncations))]
    for _ in range(flips):
        flipped = bytearray(good)
        flipped[rng.randrange(len(good))] ^= 1 << rng.randrange(8)
        damages.append(bytes(flipped))
    return damages
