"""The approach strip: a waypoint beyond a flat hazard is refused, one beside or before it is not."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from schemas import CameraInfo, Pose
from services.sampler.approach import approach_crosses

MUD, GROUND = 5, 1
OPTICAL = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)


def camera(pitch_deg: float) -> CameraInfo:
    t = np.eye(4)
    t[:3, :3] = Rotation.from_euler("y", pitch_deg, degrees=True).as_matrix() @ OPTICAL
    t[:3, 3] = (0.3, 0.0, 0.9)
    return CameraInfo(width=320, height=240, fx=160.0, fy=160.0, cx=159.5, cy=119.5, mount=Pose.from_matrix(t))


def flat_world_labels(cam: CameraInfo, mud_box=(4.0, 5.0, -1.0, 1.0)) -> np.ndarray:
    """Labels of flat ground at z = 0 with a mud rectangle (x0, x1, y0, y1) in the base frame."""
    t = cam.mount.matrix()
    u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    rays = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones(u.shape)], -1) @ t[:3, :3].T
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -t[2, 3] / rays[..., 2]
    x, y = t[0, 3] + s * rays[..., 0], t[1, 3] + s * rays[..., 1]
    x0, x1, y0, y1 = mud_box
    labels = np.where((s > 0) & (x >= x0) & (x <= x1) & (y >= y0) & (y <= y1), MUD, GROUND)
    return np.where(s > 0, labels, 0).astype(np.uint8)


def candidates(cam: CameraInfo, ground_xy) -> tuple[np.ndarray, np.ndarray]:
    """Pixels and depths of ground points (base frame, z = 0)."""
    p = np.column_stack([np.asarray(ground_xy, float), np.zeros(len(ground_xy))])
    inv = np.linalg.inv(cam.mount.matrix())
    q = p @ inv[:3, :3].T + inv[:3, 3]
    return np.column_stack([cam.fx * q[:, 0] / q[:, 2] + cam.cx, cam.fy * q[:, 1] / q[:, 2] + cam.cy]), q[:, 2]


@pytest.mark.parametrize("pitch", [0.0, 12.0])
def test_beyond_the_mud_is_refused_before_and_beside_it_is_not(pitch):
    cam = camera(pitch)
    labels = flat_world_labels(cam)
    hazard = np.zeros(256, bool)
    hazard[MUD] = True
    goals = [(8.0, 0.0), (3.0, 0.0), (8.0, 4.0), (8.0, 1.5)]
    pixels, z = candidates(cam, goals)
    crosses = approach_crosses(labels, pixels, z, cam, hazard, half_width=0.4)
    # (8, 1.5): the centre line passes y = 0.75..0.94 over the mud, inside |y| <= 1
    assert crosses.tolist() == [True, False, False, True]


def test_the_vehicle_width_counts():
    cam = camera(5.0)
    labels = flat_world_labels(cam, mud_box=(4.0, 5.0, 0.6, 2.0))  # mud just left of the centre line
    hazard = np.zeros(256, bool)
    hazard[MUD] = True
    pixels, z = candidates(cam, [(8.0, 0.0)])
    assert not approach_crosses(labels, pixels, z, cam, hazard, half_width=0.3)[0]
    assert approach_crosses(labels, pixels, z, cam, hazard, half_width=0.8)[0]


def test_no_hazard_classes_or_no_candidates_refuse_nothing():
    cam = camera(0.0)
    labels = flat_world_labels(cam)
    pixels, z = candidates(cam, [(8.0, 0.0)])
    assert not approach_crosses(labels, pixels, z, cam, np.zeros(256, bool), 0.4).any()
    hazard = np.zeros(256, bool)
    hazard[MUD] = True
    assert approach_crosses(labels, np.zeros((0, 2)), np.zeros(0), cam, hazard, 0.4).shape == (0,)
