"""SamplerNode on the in-memory bus: pairing, pose lookup, publishing, reconfiguration, bad inputs."""

import json

import numpy as np
import pytest

from schemas import (
    CameraInfo,
    ConfigUpdate,
    DepthImage,
    ExploredUpdate,
    Header,
    LabelImage,
    Odometry,
    Pose,
    Quaternion,
    Vector3,
)
from schemas.classes import CLASS_ID, CLASSES
from schemas.keys import (
    CAMERA_INFO,
    CANDIDATES,
    CONFIG,
    DEPTH,
    EXPLORED,
    HAZARDS,
    LABELS,
    ODOM,
    SAMPLER_DEBUG,
)
from schemas.regions import ExploredVoxels
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler
from services.sampler.node import SamplerNode
from services.sampler.projection import pixels_to_world, world_to_pixels
from sge.bus import MemoryHub

H, W = 24, 32
OPTICAL = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # base_link -> optical axes
POSE = Pose.planar(2.0, -3.0, 0.1, yaw=0.7)


def mount() -> Pose:
    t = np.eye(4)
    t[:3, :3] = OPTICAL
    t[:3, 3] = (0.3, 0.0, 0.6)
    return Pose.from_matrix(t)


CAMERA = CameraInfo(width=W, height=H, fx=20.0, fy=20.0, cx=15.5, cy=11.5, mount=mount())


def halves(left: str = "ground", right: str = "grass") -> np.ndarray:
    labels = np.full((H, W), CLASS_ID[left], np.uint8)
    labels[:, W // 2 :] = CLASS_ID[right]
    return labels


class Rig:
    """A sampler node, a driver that publishes its inputs and a collector of what it publishes."""

    def __init__(self, **config):
        self.hub = MemoryHub()
        self.node = SamplerNode(self.hub.bus(), SamplerConfig(**config))
        self.driver = self.hub.bus()
        self.candidates, self.debug, self.hazards = [], [], []
        self.driver.subscribe(CANDIDATES, self.candidates.append)
        self.driver.subscribe(HAZARDS, self.hazards.append)
        self.driver.subscribe(SAMPLER_DEBUG, self.debug.append)

    def send(self, topic, msg):
        self.driver.publish(topic, msg)
        self.hub.drain()

    def frame(self, stamp, labels=None, depth=None, classes=CLASSES, odom=True, camera=True, confidence=None):
        labels = halves() if labels is None else labels
        depth = np.full(labels.shape, 5.0, np.float32) if depth is None else depth
        if camera:
            self.send(CAMERA_INFO, CAMERA)
        if odom:
            self.send(ODOM, Odometry(header=Header(stamp=stamp), pose=POSE))
        self.send(LABELS, LabelImage(header=Header(stamp=stamp, frame_id="camera"), data=labels, classes=list(classes),
                                     confidence=confidence))
        self.send(DEPTH, DepthImage(header=Header(stamp=stamp, frame_id="camera"), data=depth))

    def configure(self, values, service="sampler"):
        self.driver.publish(CONFIG, ConfigUpdate(service=service, values=values), service=service)
        self.hub.drain()

    @property
    def counters(self):
        return self.node.counters


def test_candidates_are_world_points_of_their_pixels_at_the_frame_stamp():
    rig = Rig(seed=1)
    rig.frame(1.5)
    (c,) = rig.candidates
    assert c.header.stamp == 1.5 and c.header.frame_id == "world" and c.reason == ""
    assert len(c.points) == 8 and len(set(map(tuple, c.pixels.tolist()))) == 8
    assert (c.utility > 0).all()
    uv, z = world_to_pixels(c.points, CAMERA, POSE)
    np.testing.assert_allclose(uv, c.pixels, atol=1e-6)
    np.testing.assert_allclose(z, 5.0, atol=1e-6)


def test_mud_in_view_is_published_as_world_points_one_per_cell():
    rig = Rig()
    rig.frame(1.0)
    assert rig.hazards == []  # no mud, no message
    labels = halves(right="mud")
    rig.frame(2.0, labels=labels)
    (h,) = rig.hazards
    assert h.header.stamp == 2.0 and h.cell == 0.25 and len(h.points) > 0
    uv, z = world_to_pixels(h.points, CAMERA, POSE)
    u, v = np.round(uv).astype(int).T
    assert (labels[v, u] == CLASS_ID["mud"]).all()
    np.testing.assert_allclose(z, 5.0, atol=1e-6)
    cells = np.floor(h.points[:, :2] / h.cell)
    assert len(np.unique(cells, axis=0)) == len(cells)
    rig.frame(3.0, labels=np.full((H, W), CLASS_ID["mud"], np.uint8))  # nothing to sample, mud still reported
    assert rig.candidates[-1].reason and [m.header.stamp for m in rig.hazards] == [2.0, 3.0]


def test_the_labels_confidence_keeps_doubtful_pixels_from_becoming_goals():
    rig = Rig(baseline_value=0.0, m=6)
    confidence = np.ones((H, W), np.float32)
    confidence[:, : W // 4] = 0.3  # half the ground half is doubtful
    rig.frame(1.0, confidence=confidence)
    assert (rig.candidates[-1].pixels[:, 0] >= W // 4).all()
    assert rig.counters["ignored.doubtful_pixels"] == H * W // 4


def explored_left_half(rig: Rig) -> ExploredVoxels:
    """The supervisor's explored region over the ground the image's left half shows (at 5 m depth)."""
    v, u = np.mgrid[0:H, 0 : W // 2]
    points = pixels_to_world(np.column_stack([u.ravel(), v.ravel()]), np.full(u.size, 5.0), CAMERA, POSE)
    voxels = np.unique(np.floor(points).astype(np.int32), axis=0)
    rig.send(EXPLORED, ExploredUpdate(header=Header(stamp=0.5), voxel_size=1.0, voxels=voxels, full=True))
    region = ExploredVoxels()
    region.update(1.0, voxels, full=True)
    return region


def test_with_explored_draws_the_first_m_draws_off_explored_ground_are_kept():
    rig = Rig(m=4, explored_draws=8, baseline_value=0.0, seed=3)
    region = explored_left_half(rig)
    rig.frame(1.0, labels=halves("ground", "ground"))
    (c,) = rig.candidates
    assert len(c.points) == 4 and c.reason == ""
    assert not region.contains(c.points, 0.3).any()
    assert rig.counters["refused.explored"] > 0


def test_with_one_draw_a_goal_the_sampler_leaves_explored_ground_to_the_validator():
    rig = Rig(m=4, explored_draws=1, baseline_value=0.0, seed=3)
    region = explored_left_half(rig)
    for stamp in (1.0, 2.0, 3.0):
        rig.frame(stamp, labels=halves("ground", "ground"))
    points = np.concatenate([c.points for c in rig.candidates])
    assert len(points) == 12 and region.contains(points, 0.3).any()
    assert rig.counters["refused.explored"] == 0


def test_when_every_draw_is_on_explored_ground_the_set_is_empty_and_says_why():
    rig = Rig(m=4, explored_draws=4, baseline_value=0.0)
    explored_left_half(rig)
    rig.frame(1.0)  # ground on the explored left, grass (no utility) on the right
    (c,) = rig.candidates
    assert len(c.points) == 0 and c.reason == "all 16 draws on explored ground"
    assert rig.counters["refused.explored"] == 16


def test_pairs_by_stamp_in_any_order_and_waits_for_a_late_pose():
    rig = Rig()
    rig.send(CAMERA_INFO, CAMERA)
    depth = DepthImage(header=Header(stamp=2.0), data=np.full((H, W), 5.0, np.float32))
    rig.send(DEPTH, depth)
    rig.send(LABELS, LabelImage(header=Header(stamp=1.0), data=halves(), classes=list(CLASSES)))  # no depth at 1.0
    rig.send(LABELS, LabelImage(header=Header(stamp=2.0), data=halves(), classes=list(CLASSES)))
    assert rig.candidates == []  # sampled, waiting for the pose at 2.0
    rig.send(ODOM, Odometry(header=Header(stamp=2.0), pose=POSE))
    assert [c.header.stamp for c in rig.candidates] == [2.0]


def test_reconfiguration_changes_the_next_frames_distribution():
    rig = Rig(baseline_value=0.0, m=6)
    rig.frame(1.0)
    assert (rig.candidates[-1].pixels[:, 0] < W // 2).all()  # only the ground half can be drawn
    rig.configure({"roles": {"ground": "ignore", "grass": "traversable"}})
    assert rig.counters["config_applied"] == 1
    rig.frame(2.0)
    assert (rig.candidates[-1].pixels[:, 0] >= W // 2).all()  # only the grass half now


def test_favour_the_trail_changes_the_next_frames_utility():
    plain, favour = Rig(debug=True, seed=2), Rig(debug=True, seed=2)
    labels = halves("trail", "ground")
    for rig in (plain, favour):
        rig.frame(1.0, labels=labels)
    favour.configure({"roles": {"trail": {"role": "traversable", "interest": True}}})
    for rig in (plain, favour):
        rig.frame(2.0, labels=labels)
    assert plain.candidates[0] == favour.candidates[0]  # the frame before the update is the same
    depth = np.full((H, W), 5.0, np.float32)
    U_plain = plain.node.sampler.utility_map(labels, depth, list(CLASSES), CAMERA)
    u, v = favour.candidates[1].pixels.T
    assert (favour.candidates[1].utility > U_plain[v, u]).all()  # e^(1 - c_c D_l) > 0 added everywhere
    heat = lambda rig, i: rig.debug[i].data[:, W : 2 * W]  # noqa: E731
    assert np.array_equal(heat(plain, 1), heat(plain, 0)) and not np.array_equal(heat(favour, 1), heat(favour, 0))


def test_a_distance_metric_update_reaches_the_next_frames_utility():
    rig, labels = Rig(seed=3), halves(right="rock")
    rig.configure({"distance_metric": "quasi_euclidean"})
    rig.frame(1.0, labels=labels)
    U_default = Sampler(SamplerConfig()).utility_map(labels, np.full((H, W), 5.0, np.float32), list(CLASSES), CAMERA)
    u, v = rig.candidates[0].pixels.T
    assert (rig.candidates[0].utility > U_default[v, u]).all()  # longer steps: a smaller penalty near the rock


def test_updates_for_other_services_or_invalid_values_change_nothing():
    rig = Rig(baseline_value=0.0)
    rig.configure({"roles": {"ground": "ignore"}}, service="planner")
    rig.configure({"c_a": "three"})
    assert rig.counters["config_rejected"] == 1 and rig.counters["config_applied"] == 0
    rig.frame(1.0)
    assert (rig.candidates[-1].pixels[:, 0] < W // 2).all()


def test_debug_panels_only_when_enabled():
    quiet, loud = Rig(), Rig(debug=True)
    quiet.frame(1.0)
    loud.frame(1.0)
    assert quiet.debug == []
    (panel,) = loud.debug
    assert panel.data.shape == (H, 3 * W, 3) and panel.header.stamp == 1.0


def test_same_seed_same_candidates():
    a, b = Rig(seed=9), Rig(seed=9)
    for rig in (a, b):
        rig.frame(1.0)
        rig.frame(2.0)
    assert a.candidates == b.candidates


@pytest.mark.parametrize(
    "case, counter",
    [
        ("size_mismatch", "dropped.size_mismatch"),
        ("camera_size_mismatch", "dropped.size_mismatch"),
        ("no_camera_info", "dropped.no_camera_info"),
        ("stale_pose", "dropped.stale_pose"),
        ("zero_quaternion", "dropped.decode.odometry/odom"),
    ],
)
def test_unusable_frames_are_dropped_and_counted_and_the_node_keeps_running(case, counter, caplog):
    rig = Rig()
    if case == "size_mismatch":
        rig.frame(1.0, depth=np.full((H, W - 1), 5.0, np.float32))
    elif case == "camera_size_mismatch":
        rig.frame(1.0, labels=np.full((H + 2, W), 1, np.uint8), depth=np.full((H + 2, W), 5.0, np.float32))
    elif case == "no_camera_info":
        rig.frame(1.0, camera=False)
    elif case == "zero_quaternion":
        zero = Quaternion.model_construct(x=0.0, y=0.0, z=0.0, w=0.0)  # the codec refuses it
        rig.send(ODOM, Odometry.model_construct(header=Header(stamp=1.0), pose=Pose.model_construct(
            position=Vector3(), orientation=zero)))
        rig.frame(1.0, odom=False)
    else:
        rig.send(ODOM, Odometry(header=Header(stamp=0.0), pose=POSE))
        rig.frame(5.0, odom=False)
        rig.send(ODOM, Odometry(header=Header(stamp=6.0), pose=POSE))  # poses moved past the frame
    assert rig.counters[counter] == 1
    assert f"[{counter} #1]" in caplog.text
    assert rig.candidates == []
    rig.frame(10.0)
    assert [c.header.stamp for c in rig.candidates] == [10.0] and len(rig.candidates[0].points) == 8


@pytest.mark.parametrize(
    "labels, depth, reason",
    [
        (np.full((H, W), CLASS_ID["rock"], np.uint8), None, "no traversable or baseline pixel"),
        (None, np.full((H, W), np.nan, np.float32), "no pixel has valid depth"),
        (None, np.zeros((H, W), np.float32), "no pixel has valid depth"),
    ],
)
def test_all_obstacle_or_no_depth_gives_an_empty_set_with_a_reason(labels, depth, reason):
    rig = Rig()
    rig.frame(1.0, labels=labels, depth=depth)
    (c,) = rig.candidates
    assert len(c.points) == 0 and len(c.pixels) == 0 and reason in c.reason
    assert rig.counters["empty_candidates"] == 1


def test_unknown_classes_and_ids_beyond_the_table_are_counted_not_fatal():
    rig = Rig()
    labels = halves()
    labels[0, 0] = 200  # beyond the table
    classes = list(CLASSES)
    classes[CLASS_ID["grass"]] = "moss"  # a name with no role
    rig.frame(1.0, labels=labels, classes=classes)
    assert rig.counters["unknown_class"] == 1 and rig.counters["label_id_beyond_table"] == 1
    assert len(rig.candidates[0].points) == 8


def test_labels_older_than_the_newest_depth_image_are_dropped_as_stale():
    rig = Rig(max_label_age_ms=300.0)
    rig.send(CAMERA_INFO, CAMERA)
    rig.send(ODOM, Odometry(header=Header(stamp=5.0), pose=POSE))
    rig.send(DEPTH, DepthImage(header=Header(stamp=5.0), data=np.full((H, W), 5.0, np.float32)))
    rig.send(LABELS, LabelImage(header=Header(stamp=4.0), data=halves(), classes=list(CLASSES)))  # 1 s late
    assert rig.counters["dropped.stale_labels"] == 1 and rig.candidates == []
    rig.send(LABELS, LabelImage(header=Header(stamp=5.0), data=halves(), classes=list(CLASSES)))
    assert [c.header.stamp for c in rig.candidates] == [5.0]
    rig.send(DEPTH, DepthImage(header=Header(stamp=5.2), data=np.full((H, W), 5.0, np.float32)))
    rig.send(LABELS, LabelImage(header=Header(stamp=5.2), data=halves(), classes=list(CLASSES)))  # in time
    assert rig.counters["dropped.stale_labels"] == 1


def drawn(*stamps, **config) -> Rig:
    rig = Rig(m=5, **config)
    for stamp in stamps:
        rig.frame(stamp)
    return rig


def test_a_restarted_sampler_draws_what_the_one_it_replaces_would_have(tmp_path):
    undisturbed = drawn(1.0, 2.0, 3.0)
    drawn(1.0, 2.0, state_dir=tmp_path)
    restarted = Rig(m=5, state_dir=tmp_path)  # as after kill -9: nothing but the state file carried over
    restarted.frame(3.0)
    assert restarted.counters["state_restored"] == 1 and restarted.node.frames == 3
    assert np.array_equal(restarted.candidates[-1].pixels, undisturbed.candidates[-1].pixels)
    fresh = Rig(m=5, state_dir=tmp_path / "other", seed=0)
    fresh.frame(3.0)
    assert not np.array_equal(fresh.candidates[-1].pixels, undisturbed.candidates[-1].pixels)  # the seed's first draw


def test_a_sampler_killed_before_its_frame_was_done_draws_that_frame_again_as_it_did(tmp_path):
    undisturbed = drawn(1.0, 2.0, 3.0)
    drawn(1.0, 2.0, state_dir=tmp_path)  # 2.0 drawn and saved, but killed before its step was done
    restarted = drawn(2.0, 3.0, state_dir=tmp_path)  # so 2.0 comes again
    assert restarted.counters["frames_redrawn"] == 1 and restarted.node.frames == 3
    for got, want in zip(restarted.candidates, undisturbed.candidates[1:], strict=True):
        assert np.array_equal(got.pixels, want.pixels)


@pytest.mark.parametrize("text", ["{", '{"version": 1}', '{"version": 1, "seed": 0, "frames": 2, "rng": {"x": 1}}',
                                  '{"version": 1, "seed": 0, "frames": -1, "rng": {}}', "[]", '{"version": 9}'])
def test_a_sampler_state_that_does_not_restore_is_moved_aside_and_the_seed_drawn_from(tmp_path, text):
    (tmp_path / "sampler.rng.json").write_text(text)
    rig = Rig(m=5, state_dir=tmp_path)
    assert sum(n for k, n in rig.counters.items() if k.startswith("state_rejected.")) == 1
    assert [p.name.split(".bad-")[0] for p in tmp_path.iterdir() if ".bad-" in p.name] == ["sampler.rng.json"]
    rig.frame(1.0)
    assert len(rig.candidates) == 1 and (tmp_path / "sampler.rng.json").exists()


@pytest.mark.parametrize("damage", [{"before_last": {"y": 2}}, {"last_stamp": "soon"}])
def test_a_sampler_state_whose_last_frame_does_not_restore_is_moved_aside(tmp_path, damage):
    Rig(m=5, state_dir=tmp_path).frame(1.0)
    path = tmp_path / "sampler.rng.json"
    path.write_text(json.dumps(json.loads(path.read_text()) | damage))
    rig = Rig(m=5, state_dir=tmp_path)
    assert sum(n for k, n in rig.counters.items() if k.startswith("state_rejected.")) == 1 and rig.node.frames == 0


def test_a_sampler_state_of_another_seed_is_not_taken(tmp_path):
    Rig(m=5, state_dir=tmp_path, seed=1).frame(1.0)
    rig = Rig(m=5, state_dir=tmp_path, seed=0)
    assert rig.counters["state_restored"] == 0 and rig.node.frames == 0
