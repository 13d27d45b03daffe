"""Hostile input: a malformed, oversized or non-finite message is a ``DecodeError`` (never another error),
every schema declares its limits, and the limits take what the simulator sends."""

import json
import math
import struct
import typing

import annotated_types
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from schemas import (
    CameraInfo,
    ConfigUpdate,
    DecodeError,
    DepthImage,
    Header,
    LabelImage,
    NavGoal,
    NavStatus,
    Odometry,
    Plan,
    PointCloud,
    Pose,
    PoseStamped,
    Quaternion,
    RelocationGraph,
    RgbImage,
    TabooList,
    ValidatedWaypoints,
    Vector3,
    WaypointCandidates,
    decode,
    encode,
)
from schemas.base import MAX_NAME_LENGTH, ArraySpec
from schemas.classes import CLASSES
from schemas.codec import MAGIC, MAX_ARRAY_RANK, MAX_METADATA_BYTES, MAX_METADATA_DEPTH
from schemas.keys import TOPICS
from sim_bridge.config import CameraSettings, LidarSettings

from .messages import example, example_value, json_values

MODELS = sorted({t.model for t in TOPICS}, key=lambda m: m.SCHEMA)
PREFIX = struct.Struct("<4sI")


def split(data: bytes) -> tuple[dict, bytes]:
    _, n = PREFIX.unpack_from(data)
    return json.loads(data[PREFIX.size : PREFIX.size + n]), data[PREFIX.size + n :]


def join_text(meta_text: str, body: bytes = b"") -> bytes:
    raw = meta_text.encode()
    return PREFIX.pack(MAGIC, len(raw)) + raw + body


def join(meta: dict, body: bytes = b"") -> bytes:
    return join_text(json.dumps(meta), body)


def rejected(data: bytes, model, match: str | None = None) -> str:
    with pytest.raises(DecodeError, match=match) as e:
        decode(data, model)
    return str(e.value)


def decodes_or_is_rejected(data: bytes, model) -> None:
    """The one acceptable outcome of any bytes: a valid message of the model, or a DecodeError."""
    try:
        msg = decode(data, model)
    except DecodeError:
        return
    assert type(msg) is model
    assert decode(encode(msg), model) == msg


def waypoints() -> tuple[dict, bytes]:
    return split(encode(example(ValidatedWaypoints)))


def rewritten(change) -> bytes:
    meta, body = waypoints()
    change(meta)
    return join(meta, body)


@pytest.mark.parametrize("rank", [MAX_ARRAY_RANK + 1, 65, 200])
def test_an_array_of_too_many_dimensions_is_rejected(rank):
    def change(meta):
        meta["arrays"][0] = ["float64", [1] * rank, 0, 8]

    rejected(rewritten(change), ValidatedWaypoints, match="dimensions")


def nested_config(depth: int) -> bytes:
    value = "[" * depth + "]" * depth
    return join_text(f'{{"schema":"sge.ConfigUpdate","version":1,"fields":{{"service":"s","values":{{"a":{value}}}}},'
                     '"arrays":[]}')


@pytest.mark.parametrize("depth", [MAX_METADATA_DEPTH, 900, 100_000])
def test_deeply_nested_metadata_is_rejected(depth):
    rejected(nested_config(depth), ConfigUpdate, match="nested deeper")


def test_moderately_nested_config_values_decode():
    assert decode(nested_config(5), ConfigUpdate).values == {"a": [[[[[]]]]]}


def test_oversized_metadata_is_rejected_before_parsing():
    padded = json.dumps({"schema": "sge.ConfigUpdate", "version": 1, "fields": {"service": "s"}, "arrays": []})
    rejected(join_text(padded + " " * MAX_METADATA_BYTES), ConfigUpdate, match="metadata of")


def first_array(i: int, value):
    return lambda meta: meta["arrays"][0].__setitem__(i, value)


MALFORMED = {
    "shape with a bool": first_array(1, [True, 3]),
    "shape with a float": first_array(1, [2.0, 3]),
    "offset a bool": first_array(2, True),
    "empty array with a huge dimension": first_array(1, [0, 2**62]),
    "empty array whose other dimensions overflow": first_array(1, [0] + [2**31] * 7),
    "dimension past 64 bits": first_array(1, [2**64, 0]),
    "array reference a bool": lambda meta: meta["fields"]["points"].update({"__nd__": True}),
    "array referenced twice": lambda meta: meta["fields"].update(utility=meta["fields"]["points"]),
    "array not referenced": lambda meta: meta["arrays"].append(["float64", [0], 0, 0]),
    "array table missing": lambda meta: meta.pop("arrays"),
    "array table too long": lambda meta: meta["arrays"].extend([["uint8", [0], 0, 0]] * 100),
    "fields a list": lambda meta: meta.update(fields=[1, 2]),
    "fields missing": lambda meta: meta.pop("fields"),
    "schema missing": lambda meta: meta.pop("schema"),
    "version a bool": lambda meta: meta.update(version=True),
    "header a list": lambda meta: meta["fields"].update(header=[0.0, "world", 0]),
    "counts a string": lambda meta: meta["fields"].update(rejected="many"),
    "unknown field": lambda meta: meta["fields"].update(extra=1),
    "lone surrogate in a string": lambda meta: meta["fields"]["header"].update(frame_id="\ud800"),
    "lone surrogate in a key": lambda meta: meta["fields"].update(rejected={"\udfff": 1}),
    "integer past 64 bits": lambda meta: meta["fields"]["header"].update(seq=2**64),
    "frame id too long": lambda meta: meta["fields"]["header"].update(frame_id="f" * (MAX_NAME_LENGTH + 1)),
    "stamp NaN": lambda meta: meta["fields"]["header"].update(stamp=math.nan),
    "stamp infinite": lambda meta: meta["fields"]["header"].update(stamp=-math.inf),
    "stamp a bit flip away": lambda meta: meta["fields"]["header"].update(stamp=2.6e188),
    "stamp the string nan": lambda meta: meta["fields"]["header"].update(stamp="nan"),
    "points as a JSON list with NaN": lambda meta: meta["fields"].update(points=[[math.nan, 0, 0]]),
}


@pytest.mark.parametrize("change", MALFORMED.values(), ids=MALFORMED.keys())
def test_malformed_metadata_is_rejected(change):
    rejected(rewritten(change), ValidatedWaypoints)


def test_an_integer_of_thousands_of_digits_is_rejected():
    meta, body = waypoints()
    meta["fields"]["header"]["seq"] = 123456789
    text = json.dumps(meta).replace("123456789", "7" * 5000)
    rejected(join_text(text, body), ValidatedWaypoints, match="digits")


def test_a_memoryview_of_another_format_or_a_non_buffer_is_rejected():
    rejected(memoryview(np.zeros(4)), ValidatedWaypoints)
    with pytest.raises(DecodeError):
        decode("not bytes", ValidatedWaypoints)  # type: ignore[arg-type]


def field_spec(f) -> ArraySpec | None:
    """The array spec of a field, optional ones (``Array(...) | None``) included."""
    inner = [m for a in typing.get_args(f.annotation) for m in getattr(a, "__metadata__", ())]
    return next((m for m in [*f.metadata, *inner] if isinstance(m, ArraySpec)), None)


ARRAY_LIMITS = [(m, name, dim, most) for m in MODELS for name, f in m.model_fields.items() if field_spec(f)
                for dim, most in enumerate(field_spec(f).max_leading)]


def sized(model, field: str, dim: int, n: int) -> np.ndarray:
    spec = field_spec(model.model_fields[field])
    lead = spec.ndim - len(spec.trailing)
    return np.zeros(tuple(n if d == dim else 1 for d in range(lead)) + spec.trailing, spec.dtype)


def test_every_array_field_has_its_limits_under_test():
    arrays = {(m, f) for m in MODELS for f, v in example(m).__dict__.items() if isinstance(v, np.ndarray)}
    assert arrays == {(m, f) for m, f, _, _ in ARRAY_LIMITS}


@pytest.mark.parametrize("model,field,dim,limit", ARRAY_LIMITS,
                         ids=[f"{m.SCHEMA}.{f}[{d}]" for m, f, d, _ in ARRAY_LIMITS])
def test_an_array_at_its_limit_passes_and_one_past_it_is_rejected(model, field, dim, limit):
    base = example(model)
    at_limit = model.model_validate({**base.__dict__, field: sized(model, field, dim, limit)})
    assert decode(encode(at_limit), model) == at_limit
    past = sized(model, field, dim, limit + 1)
    with pytest.raises(ValidationError):
        model.model_validate({**base.__dict__, field: past})
    message = rejected(encode(base.model_copy(update={field: past})), model)
    assert field in message and str(limit) in message


def sized_value(annotation, n: int):
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is dict:
        return {f"k{i}": example_value(args[1], [], i) for i in range(n)}
    if origin is list:
        return [example_value(args[0], [], i) for i in range(n)]
    return "s" * n


LENGTH_LIMITS = [(m, name, meta.max_length) for m in MODELS for name, f in m.model_fields.items()
                 for meta in f.metadata if isinstance(meta, annotated_types.MaxLen)]


@pytest.mark.parametrize("model,field,limit", LENGTH_LIMITS, ids=[f"{m.SCHEMA}.{f}" for m, f, _ in LENGTH_LIMITS])
def test_a_string_list_or_dict_at_its_limit_passes_and_one_past_it_is_rejected(model, field, limit):
    annotation = model.model_fields[field].annotation
    base = example(model)
    at_limit = model.model_validate({**base.__dict__, field: sized_value(annotation, limit)})
    assert decode(encode(at_limit), model) == at_limit
    past = sized_value(annotation, limit + 1)
    message = rejected(encode(base.model_copy(update={field: past})), model)
    assert field in message and str(limit) in message


def test_the_limits_cover_the_messages_that_carry_counts_names_and_text():
    limited = {f"{m.SCHEMA}.{f}" for m, f, _ in LENGTH_LIMITS}
    assert {"sge.Diagnostics.counters", "sge.Diagnostics.service", "sge.ConfigUpdate.values", "sge.LabelImage.classes",
            "sge.Sequenced.items", "sge.NavStatus.reason", "sge.SyncReply.taken"} <= limited


def test_a_frame_id_past_its_limit_is_rejected():
    msg = PoseStamped()
    rejected(encode(msg.model_copy(update={"header": Header.model_construct(frame_id="f" * 257)})), PoseStamped)
    assert decode(encode(msg.model_copy(update={"header": Header(frame_id="f" * 256)})), PoseStamped).header.frame_id


def camera_frames(camera: CameraSettings) -> list:
    h, w = camera.height, camera.width
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.2, 20.0, (h, w)).astype(np.float32)
    depth[::7, ::5], depth[1::9, ::3] = 0.0, np.nan  # no return, both spellings
    labels = rng.integers(0, len(CLASSES), (h, w), dtype=np.uint8)
    rgb = rng.integers(0, 256, (h, w, 3), dtype=np.uint8)
    header = Header(stamp=12.5, frame_id="camera", seq=3)
    return [
        RgbImage(header=header, data=rgb),
        RgbImage(header=header, data=np.hstack([rgb, rgb, rgb])),  # the sampler's debug panels
        DepthImage(header=header, data=depth),
        LabelImage(header=header, data=labels, classes=list(CLASSES), confidence=rng.random((h, w), np.float32)),
        CameraInfo(header=header, width=w, height=h, fx=w / 2, fy=w / 2, cx=(w - 1) / 2, cy=(h - 1) / 2,
                   mount=Pose.planar(0.3, 0.0, 0.6, yaw=0.1)),
    ]


def lidar_scans(lidar: LidarSettings) -> list[PointCloud]:
    out = []
    for columns in (lidar.columns, 1800):  # the simulator's, and a real VLP-16's at 10 Hz
        n = lidar.beams * columns
        xyz = np.random.default_rng(1).uniform(-130, 130, (n, 3)).astype(np.float32)
        xyz[::97] = np.nan
        out.append(PointCloud(header=Header(stamp=3.0, frame_id="lidar"), xyz=xyz,
                              time=np.linspace(0, 0.1, n, dtype=np.float32), intensity=np.ones(n, np.float32),
                              sensor_pose=Pose.planar(0.0, 0.0, 0.75)))
    return out


SIMULATOR_MESSAGES = camera_frames(CameraSettings()) + lidar_scans(LidarSettings())


@pytest.mark.parametrize("msg", SIMULATOR_MESSAGES, ids=["rgb", "debug", "depth", "labels", "info", "lidar", "vlp16"])
def test_the_simulators_default_frames_and_scans_pass(msg):
    assert decode(encode(msg), type(msg)) == msg


NON_FINITE = [math.nan, math.inf, -math.inf]


@pytest.mark.parametrize("yaw", NON_FINITE)
def test_a_look_goal_with_a_non_finite_yaw_is_rejected(yaw):
    goal = NavGoal(goal_id=1, position=Vector3(x=1.0), kind="look", yaw=0.5)
    with pytest.raises(ValidationError):
        NavGoal(goal_id=1, position=Vector3(), kind="look", yaw=yaw)
    rejected(encode(goal.model_copy(update={"yaw": yaw})), NavGoal, match="yaw")


BAD_ROTATIONS = [(0, 0, 0, 0), (math.nan, 0, 0, 1), (0, 0, 0, math.inf), (2, 0, 0, 0), (1e200, 0, 0, 1e200)]


@pytest.mark.parametrize("q", BAD_ROTATIONS, ids=str)
def test_a_quaternion_that_is_not_a_rotation_is_rejected(q):
    with pytest.raises(ValidationError):
        Quaternion(x=q[0], y=q[1], z=q[2], w=q[3])
    pose = Pose.model_construct(position=Vector3(), orientation=Quaternion.model_construct(x=q[0], y=q[1], z=q[2], w=q[3]))
    rejected(encode(Odometry(header=Header(stamp=1.0)).model_copy(update={"pose": pose})), Odometry, match="orientation")


def test_rotations_from_yaw_and_from_matrices_pass():
    for yaw in np.linspace(-np.pi, np.pi, 9):
        pose = Pose.planar(1.0, 2.0, yaw=float(yaw))
        assert Pose.from_matrix(pose.matrix()).yaw == pytest.approx(pose.yaw)


@pytest.mark.parametrize("value", [*NON_FINITE, 2.6e188, -1.0000001e6])
@pytest.mark.parametrize("model,field", [(ValidatedWaypoints, "points"), (WaypointCandidates, "points"),
                                         (Plan, "points"), (TabooList, "centres")])
def test_coordinates_must_be_finite_and_on_the_site(model, field, value):
    base = example(model)
    points = getattr(base, field).copy()
    points[1, 0] = value
    with pytest.raises(ValidationError):
        model.model_validate({**base.__dict__, field: points})
    rejected(encode(base.model_copy(update={field: points})), model, match=field)


def test_a_bit_flipped_waypoint_is_rejected_where_it_lands_in_the_array_bytes():
    msg = ValidatedWaypoints(points=np.array([[2.0, 1.0, 0.0]]), utility=np.ones(1, np.float32))
    data = bytearray(encode(msg))
    at = len(data) - msg.points.nbytes - msg.utility.nbytes  # x of the first point
    data[at : at + 8] = struct.pack("<d", 2.6e188)
    rejected(bytes(data), ValidatedWaypoints, match="points")


@pytest.mark.parametrize("update", [{"distance_remaining": math.inf}, {"path_length": math.nan},
                                    {"path_length": -1.0}, {"reason": "r" * 5000}], ids=str)
def test_nav_status_distances_are_finite_lengths(update):
    rejected(encode(NavStatus(goal_id=1).model_copy(update=update)), NavStatus)


def test_camera_intrinsics_must_be_finite():
    camera = SIMULATOR_MESSAGES[4]
    for update in ({"fx": math.nan}, {"cy": math.inf}, {"width": 4097}):
        rejected(encode(camera.model_copy(update=update)), CameraInfo)


def test_the_relocation_graphs_edges_must_join_its_nodes():
    graph = RelocationGraph(nodes=np.zeros((3, 3)), edges=np.array([[0, 1], [1, 2]], np.int32))
    for edges in ([[0, 3]], [[-1, 0]]):
        with pytest.raises(ValidationError):
            RelocationGraph(nodes=graph.nodes, edges=np.array(edges, np.int32))
        rejected(encode(graph.model_copy(update={"edges": np.array(edges, np.int32)})), RelocationGraph, match="edges")


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.SCHEMA)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_mutated_bytes_decode_or_raise_decode_error(model, data):
    raw = bytearray(encode(example(model)))
    for _ in range(data.draw(st.integers(1, 6), label="mutations")):
        kind = data.draw(st.sampled_from(["flip", "truncate", "extend", "overwrite"]))
        if kind == "flip" and raw:
            bit = data.draw(st.integers(0, 8 * len(raw) - 1))
            raw[bit // 8] ^= 1 << (bit % 8)
        elif kind == "truncate":
            del raw[data.draw(st.integers(0, len(raw))) :]
        elif kind == "extend":
            raw += data.draw(st.binary(min_size=1, max_size=64))
        elif raw:
            at = data.draw(st.integers(0, len(raw) - 1))
            raw[at : at + 8] = data.draw(st.binary(min_size=1, max_size=8))
    decodes_or_is_rejected(bytes(raw), model)


def places(value, out: list) -> list:
    """Every (container, key) in a JSON tree, so any one node can be replaced."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for k, v in items:
        out.append((value, k))
        places(v, out)
    return out


hostile_numbers = (st.integers(-(2**70), 2**70) | st.floats() | st.sampled_from([True, False, 2.6e188, -0.0, 2**63]))


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.SCHEMA)
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_metadata_with_a_node_replaced_decodes_or_raises_decode_error(model, data):
    meta, body = split(encode(example(model)))
    for _ in range(data.draw(st.integers(1, 3), label="replacements")):
        spots = places(meta, [])
        container, key = data.draw(st.sampled_from(spots)) if spots else (meta, "fields")
        container[key] = data.draw(json_values | hostile_numbers)
    decodes_or_is_rejected(join(meta, body), model)
