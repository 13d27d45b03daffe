"""Messages built generically from each model's fields, so a new schema is covered without new test code.

``strategy(model)`` is a hypothesis strategy; ``example(model)`` one deterministic, non-trivial
instance (used by the two-process Zenoh test, where both ends must build the same message). Both keep
to each field's declared limits; a quaternion is drawn as a rotation (a unit quaternion).
"""

from __future__ import annotations

import types
import typing
from typing import Any, Literal, Union

import annotated_types
import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from pydantic import BaseModel, ValidationError
from pydantic.fields import FieldInfo
from pydantic.types import AllowInfNan

from schemas.base import ArraySpec
from schemas.geometry import Quaternion

INT64 = (-(2**63), 2**63 - 1)
json_scalars = st.none() | st.booleans() | st.integers(*INT64) | st.floats() | st.text(max_size=8)
json_values = st.recursive(
    json_scalars, lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
)


def _bounds(metadata: list[Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for m in metadata:
        if isinstance(m, FieldInfo):  # a constraint inside a nested Annotated type, e.g. ``Finite | None``
            out.update(_bounds(m.metadata))
        elif isinstance(m, AllowInfNan) and not m.allow_inf_nan:
            out["finite"] = True
        elif isinstance(m, annotated_types.Gt):
            out["gt"] = m.gt
        elif isinstance(m, annotated_types.Ge):
            out["ge"] = m.ge
        elif isinstance(m, annotated_types.Lt):
            out["lt"] = m.lt
        elif isinstance(m, annotated_types.Le):
            out["le"] = m.le
    return out


def _floats(b: dict[str, Any]) -> st.SearchStrategy:
    if not b:
        return st.floats()  # nan and +-inf included: the wire must carry them
    if b.keys() == {"finite"}:
        return st.floats(allow_nan=False, allow_infinity=False)
    return st.floats(
        min_value=b.get("gt", b.get("ge")), max_value=b.get("lt", b.get("le")),
        exclude_min="gt" in b, exclude_max="lt" in b, allow_nan=False, allow_infinity=False,
    )  # fmt: skip


def _ints(b: dict[str, Any]) -> st.SearchStrategy:
    lo = b["gt"] + 1 if "gt" in b else b.get("ge", INT64[0])
    hi = b["lt"] - 1 if "lt" in b else b.get("le", INT64[1])
    return st.integers(lo, hi)


def _unit(values: tuple[float, ...]) -> dict[str, float]:
    norm = float(np.linalg.norm(values))
    return dict(zip("xyzw", (v / norm for v in values), strict=True))


quaternions = (
    st.tuples(*[st.floats(-1, 1)] * 4).filter(lambda q: np.linalg.norm(q) > 0.1).map(lambda q: Quaternion(**_unit(q)))
)


def _array(spec: ArraySpec) -> st.SearchStrategy:
    lead = spec.ndim - len(spec.trailing)
    shapes = hnp.array_shapes(min_dims=lead, max_dims=lead, min_side=0, max_side=4).map(lambda s: s + spec.trailing)
    if lead == 0:
        shapes = st.just(spec.trailing)
    if spec.max_abs is not None:
        width = np.dtype(spec.dtype).itemsize * 8
        bound = min(spec.max_abs, float(np.finfo(spec.dtype).max))
        return hnp.arrays(np.dtype(spec.dtype), shapes, elements=st.floats(-bound, bound, width=width))
    return hnp.arrays(np.dtype(spec.dtype), shapes)


def for_type(tp: Any, metadata: list[Any]) -> st.SearchStrategy:
    """A strategy for one annotation; ``metadata`` carries pydantic constraints and ArraySpecs."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    spec = next((m for m in metadata if isinstance(m, ArraySpec)), None)
    if spec is not None:
        return _array(spec)
    if origin is typing.Annotated:
        return for_type(args[0], [*metadata, *tp.__metadata__])
    if origin in (Union, types.UnionType):
        return st.one_of([for_type(a, metadata) for a in args])
    if origin is Literal:
        return st.sampled_from(args)
    if origin is list:
        return st.lists(for_type(args[0], []), max_size=3)
    if origin is dict:
        return st.dictionaries(st.text(max_size=8), for_type(args[1], []), max_size=3)
    if origin is tuple:
        return st.tuples(*(for_type(a, []) for a in args))
    if tp is type(None):
        return st.none()
    if tp is Any:
        return json_values
    if tp is bool:
        return st.booleans()
    if tp is int:
        return _ints(_bounds(metadata))
    if tp is float:
        return _floats(_bounds(metadata))
    if tp is str:
        return st.text(max_size=12)
    if tp is Quaternion:
        return quaternions
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return strategy(tp)
    raise TypeError(f"no strategy for field type {tp!r}: extend tests/foundation/messages.py")


def _build(model: type[BaseModel], values: dict[str, Any]) -> BaseModel | None:
    try:
        return model(**values)
    except ValidationError:  # a check across fields (a graph's edges must index its nodes)
        return None


def strategy(model: type[BaseModel]) -> st.SearchStrategy:
    fields = {name: for_type(f.annotation, list(f.metadata)) for name, f in model.model_fields.items()}
    return st.fixed_dictionaries(fields).map(lambda values: _build(model, values)).filter(lambda m: m is not None)


def example_value(tp: Any, metadata: list[Any], salt: int) -> Any:
    """A deterministic value of the annotation, varied by ``salt`` so that fields differ."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    spec = next((m for m in metadata if isinstance(m, ArraySpec)), None)
    if spec is not None:
        lead = spec.ndim - len(spec.trailing)
        shape = (3 + salt % 3,) * lead + spec.trailing
        values = np.arange(int(np.prod(shape)), dtype=np.float64).reshape(shape) + salt
        if spec.dtype == "bool":
            return values % 2 == 0
        if np.dtype(spec.dtype).kind in "iu":
            values %= 3  # small: valid indices into the message's other arrays, which have at least 3 rows
        return values.astype(spec.dtype)
    if origin is typing.Annotated:
        return example_value(args[0], [*metadata, *tp.__metadata__], salt)
    if origin in (Union, types.UnionType):
        return example_value(next(a for a in args if a is not type(None)), metadata, salt)
    if origin is Literal:
        return args[salt % len(args)]
    if origin is list:
        return [example_value(args[0], [], salt + i) for i in range(2)]
    if origin is dict:
        return {f"k{i}": example_value(args[1], [], salt + i) for i in range(2)}
    if origin is tuple:
        return tuple(example_value(a, [], salt + i) for i, a in enumerate(args))
    if tp is Any:
        return {"n": salt, "x": [1.5, None, "s"]}
    if tp is bool:
        return salt % 2 == 1
    if tp is int:
        return 1 + salt
    if tp is float:
        return 0.25 + salt
    if tp is str:
        return f"s{salt}"
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return example(tp, salt)
    raise TypeError(f"no example for field type {tp!r}: extend tests/foundation/messages.py")


def example(model: type[BaseModel], salt: int = 0) -> BaseModel:
    values = {}
    for i, (name, f) in enumerate(model.model_fields.items()):
        values[name] = example_value(f.annotation, list(f.metadata), salt + i)
    if model is Quaternion:
        values = _unit(tuple(values[k] for k in "xyzw"))
    return model(**values)
