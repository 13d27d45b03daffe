"""Every schema in the key registry survives encode -> decode unchanged, for any valid content."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from schemas import decode, encode
from schemas.base import Message
from schemas.keys import MODELS, TOPICS

from .messages import example, strategy

MODELS_IN_REGISTRY = sorted({t.model for t in TOPICS}, key=lambda m: m.SCHEMA)


@pytest.mark.parametrize("model", MODELS_IN_REGISTRY, ids=lambda m: m.SCHEMA)
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_round_trip(model, data):
    msg = data.draw(strategy(model))
    back = decode(encode(msg), model)
    assert back == msg
    assert type(back) is model


@pytest.mark.parametrize("model", MODELS_IN_REGISTRY, ids=lambda m: m.SCHEMA)
def test_decoded_arrays_keep_dtype_and_shape(model):
    msg = example(model)
    back = decode(encode(msg), model)
    for name in type(msg).model_fields:
        a, b = getattr(msg, name), getattr(back, name)
        if isinstance(a, np.ndarray):
            assert (b.dtype, b.shape) == (a.dtype, a.shape)


def test_registry_binds_each_schema_name_to_one_model():
    assert all(issubclass(m, Message) and m.SCHEMA for m in MODELS_IN_REGISTRY)
    assert len({m.SCHEMA for m in MODELS_IN_REGISTRY}) == len(MODELS_IN_REGISTRY) == len(MODELS)


def test_keys_live_under_the_robot():
    for topic in TOPICS:
        key = topic.key("r2", "odometry")
        assert key.startswith("sge/r2/") and not key.startswith("/") and "//" not in key


def test_nan_in_nested_models_compares_equal():
    msg = example(MODELS["sge.Diagnostics"]).model_copy(update={"uptime_s": float("nan")})
    assert decode(encode(msg), type(msg)) == msg


@pytest.mark.parametrize("content", [{"__nd__": 0}, {"__nd__": -1}, {"__esc__": 2}, {"__nd__": 1, "x": 2}])
def test_a_dict_whose_keys_look_like_the_codecs_markers_round_trips(content):
    from schemas import Header, ValidatedWaypoints

    msg = ValidatedWaypoints(header=Header(), points=np.zeros((1, 3)), utility=np.ones(1, np.float32), rejected=content)
    assert decode(encode(msg), ValidatedWaypoints).rejected == content
