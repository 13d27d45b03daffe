"""Pixel + depth -> optical frame -> world, with the camera pose at the stamp, and back."""

import numpy as np
from scipy.spatial.transform import Rotation

from schemas import CameraInfo, Pose
from services.sampler.projection import pixels_to_optical, pixels_to_world, world_to_pixels

OPTICAL = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)  # columns: optical x, y, z in base_link


def pose(rotation: Rotation, translation) -> Pose:
    t = np.eye(4)
    t[:3, :3] = rotation.as_matrix()
    t[:3, 3] = translation
    return Pose.from_matrix(t)


def tilted_mount() -> Pose:
    """Camera 0.4 m forward, 0.7 m up, pitched 10 degrees down, the optical axes on top."""
    t = np.eye(4)
    t[:3, :3] = Rotation.from_euler("y", 10, degrees=True).as_matrix() @ OPTICAL
    t[:3, 3] = (0.4, 0.05, 0.7)
    return Pose.from_matrix(t)


CAMERA = CameraInfo(width=640, height=480, fx=320.0, fy=318.0, cx=319.5, cy=241.0, mount=tilted_mount())
BASE = pose(Rotation.from_euler("zyx", [35, 3, -2], degrees=True), (12.0, -4.0, 1.5))


def test_a_known_world_point_round_trips_through_its_pixel():
    camera_origin = (BASE.matrix() @ CAMERA.mount.matrix())[:3, 3]
    point = camera_origin + np.array([4.0, 2.5, -0.8])  # in front of the camera (yaw 35 degrees)
    uv, z = world_to_pixels(point, CAMERA, BASE)
    assert 0 <= uv[0, 0] < 640 and 0 <= uv[0, 1] < 480 and z[0] > 0
    np.testing.assert_allclose(pixels_to_world(uv, z, CAMERA, BASE), [point], atol=1e-9)


def test_the_principal_point_lies_on_the_optical_axis_by_the_pinhole_formula():
    optical = pixels_to_optical([[319.5, 241.0], [639.5, 241.0], [319.5, 0.0]], [2.0, 2.0, 3.0], CAMERA)
    np.testing.assert_allclose(optical, [[0, 0, 2], [320 * 2 / 320, 0, 2], [0, -241 * 3 / 318, 3]])
    level = CAMERA.model_copy(update={"mount": pose(Rotation.from_matrix(OPTICAL), (0.4, 0.0, 0.7))})
    world = pixels_to_world([[319.5, 241.0]], [2.0], level, Pose.planar(1.0, 2.0, 0.0, yaw=np.pi / 2))
    np.testing.assert_allclose(world, [[1.0, 2.0 + 0.4 + 2.0, 0.7]], atol=1e-12)  # 2 m along the base's x = world y
