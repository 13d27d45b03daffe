"""On the simulator's frames: ours equals the reference, and candidates land on the world's surface."""

import numpy as np
import pytest

from schemas import Pose
from services.sampler.config import SamplerConfig
from services.sampler.core import Sampler, depth_range
from services.sampler.projection import pixels_to_world
from sim_bridge.config import CameraSettings
from sim_bridge.dataset import render_at, render_frames, sample_poses
from sim_bridge.sensors import Camera, base_matrix
from sim_bridge.worlds import make_world

from . import reference


@pytest.fixture(scope="module")
def campus():
    return make_world("campus", seed=0)


@pytest.mark.parametrize("world", ["campus", "mine"])
def test_ours_equals_the_reference_on_simulator_frames(world, campus):
    w = campus if world == "campus" else make_world(world, seed=0)
    config = SamplerConfig()
    for _rgb, depth, labels, camera in render_frames(w, 2, 96, 72, seed=1):
        ours = Sampler(config).utility_map(labels.data, depth.data, labels.classes, camera)
        ref = reference.utility(labels.data, depth.data, labels.classes, config, depth_range(config, camera))
        np.testing.assert_allclose(ours, ref, rtol=1e-5, atol=1e-4)


def test_candidates_lie_on_the_surface_the_camera_saw(campus):
    rng = np.random.default_rng(2)
    camera = Camera(CameraSettings(width=96, height=72))
    poses = sample_poses(campus, 3, rng)
    sampler = Sampler(SamplerConfig(seed=3))
    noise_free = render_at(campus, poses, camera, None)
    for (_rgb, depth, labels, info), (x, y, z, yaw) in zip(noise_free, poses, strict=True):
        selection = sampler.select(labels.data, depth.data, labels.classes, info)
        world_T_base = base_matrix(x, y, z, yaw)
        points = pixels_to_world(selection.pixels, selection.depth, info, Pose.from_matrix(world_T_base))
        origin, rays = camera.pixel_ray(selection.pixels.astype(float), world_T_base)
        ranges, _, _ = campus.raycast(np.broadcast_to(origin, rays.shape), rays)
        surface = origin + rays * ranges[:, None]
        # Noise-free depth: the same point to 1e-4 of the range (half a pixel off would be 1.5 %).
        assert (np.linalg.norm(points - surface, axis=1) < 1e-4 * selection.depth).all()
