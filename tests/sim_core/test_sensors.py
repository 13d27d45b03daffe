import numpy as np

from sim_bridge.config import CameraSettings, LidarSettings
from sim_bridge.sensors import Camera, Lidar, base_matrix
from sim_bridge.sim import Simulator

from .conftest import sim_config


def analytic_ranges(origin, dirs, half=10.0, wall_height=2.0):
    """First hit of each ray in the box: the floor z = 0 or an inner wall face x, y = ±half below its top."""
    t = np.full(len(dirs), np.inf)
    down = dirs[:, 2] < 0
    t[down] = -origin[2] / dirs[down, 2]
    for axis in (0, 1):
        for sign in (-1, 1):
            with np.errstate(divide="ignore", invalid="ignore"):
                tw = (sign * half - origin[axis]) / dirs[:, axis]
            z = origin[2] + tw * dirs[:, 2]
            ok = (tw > 0) & (z >= 0) & (z <= wall_height)
            t = np.where(ok & (tw < t), tw, t)
    return t


def test_lidar_ranges_match_the_box_analytically(box):
    lidar = Lidar(LidarSettings())
    pose = base_matrix(1.5, -2.0, 0.0, 0.4)
    ranges, faces, world_T_lidar, dirs = lidar.cast(box, pose)
    expected = analytic_ranges(world_T_lidar[:3, 3], dirs.astype(float))
    assert np.isfinite(ranges).mean() > 0.6 and (~np.isfinite(ranges)).any()  # upper beams pass over the walls
    np.testing.assert_array_equal(np.isfinite(ranges), np.isfinite(expected))
    hit = np.isfinite(expected)
    np.testing.assert_allclose(ranges[hit], expected[hit], atol=2e-4)
    assert world_T_lidar[2, 3] == 0.75


def test_lidar_pattern_noise_and_times(box):
    s = LidarSettings()
    lidar = Lidar(s)
    elevations = np.degrees(np.arcsin(lidar.dirs[:, 2]))
    assert np.isclose(elevations.min(), -15, atol=1e-3) and np.isclose(elevations.max(), 15, atol=1e-3)
    assert len(np.unique(elevations.round(3))) == 16 and lidar.rays == 16 * 900
    scan = lidar.scan(box, base_matrix(0, 0, 0, 0), np.random.default_rng(3))
    clean, _, _, _ = lidar.cast(box, base_matrix(0, 0, 0, 0))
    error = np.linalg.norm(scan.points, axis=1) - clean[scan.ray]
    assert abs(error.std() - 0.008) < 0.0005 and abs(error.mean()) < 0.0005
    np.testing.assert_allclose(scan.points / np.linalg.norm(scan.points, axis=1, keepdims=True), lidar.dirs[scan.ray],
                               atol=1e-5)  # in the lidar frame
    assert scan.time.min() == 0 and scan.time.max() < 0.2
    assert np.all(np.diff(scan.time) >= 0)  # columns in sweep order
    column_azimuth = np.arctan2(lidar.dirs[::16, 1], lidar.dirs[::16, 0]) % (2 * np.pi)
    assert np.all(np.diff(column_azimuth) > 0)


def test_custom_beams_and_columns():
    lidar = Lidar(LidarSettings(beams=32, columns=360, fov_deg=40))
    assert lidar.rays == 32 * 360
    assert np.isclose(np.degrees(np.arcsin(lidar.dirs[:, 2])).max(), 20, atol=1e-3)


def test_camera_round_trips_a_point_to_its_pixel(box):
    camera = Camera(CameraSettings())
    pose = base_matrix(-3.0, 1.0, 0.0, 0.3)
    point = np.array([10.0, 2.5, 0.8])  # on the +x wall
    (uv,), (z,) = camera.project(point[None], pose)
    assert 0 <= uv[0] < 320 and 0 <= uv[1] < 240
    origin, direction = camera.pixel_ray(uv, pose)
    r, cls, _ = box.raycast(origin[None], direction)
    np.testing.assert_allclose(origin + r[0] * direction[0], point, atol=1e-4)
    frame = camera.render(box, pose, None)
    u, v = np.round(uv).astype(int)
    assert frame.labels[v, u] == 8  # wall
    depth = frame.depth[v, u]
    optical = np.array([(u - camera.cx) / camera.fx * depth, (v - camera.cy) / camera.fy * depth, depth, 1.0])
    back = camera.world_T_optical(pose) @ optical
    assert np.linalg.norm(back[:3] - point) < 0.05  # within a pixel's footprint at 13 m
    assert abs(depth - z) < 0.05


def test_depth_is_along_the_optical_axis_not_the_ray(box):
    camera = Camera(CameraSettings(pitch_deg=0.0))
    pose = base_matrix(0.0, 0.0, 0.0, 0.0)
    frame = camera.render(box, pose, None)
    wall_rows = frame.labels[:, 0] == 8
    # looking straight at the x = +10 wall: every wall pixel has depth 10 - 0.3 (mount offset)
    wall = frame.labels == 8
    np.testing.assert_allclose(frame.depth[wall & (frame.depth > 0)], 9.7, atol=1e-3)
    assert wall_rows.any()


def test_camera_intrinsics_follow_the_field_of_view():
    camera = Camera(CameraSettings(width=640, height=480, hfov_deg=60, pitch_deg=0.0, mount_xyz=(0.0, 0.0, 0.0)))
    assert np.isclose(camera.fx, 320 / np.tan(np.radians(30))) and camera.fx == camera.fy
    # a point 30° to the right of straight ahead lies on the right image border (pixel edge 639.5)
    right = np.array([[np.cos(np.radians(30)), -np.sin(np.radians(30)), 0.0]]) * 5
    uv, depth = camera.project(right, np.eye(4))
    np.testing.assert_allclose(uv[0], [639.5, 239.5], atol=1e-9)
    assert np.isclose(depth[0], 5 * np.cos(np.radians(30)))


def test_camera_noise_dropout_and_published_info(tmp_path, box):
    sim = Simulator(sim_config(tmp_path, camera_enabled=True), box)
    frame = sim.camera.render(box, sim.world_T_base(), np.random.default_rng(0))
    clean = sim.camera.render(box, sim.world_T_base(), None)
    valid = clean.depth > 0
    dropped = valid & (frame.depth == 0)
    assert 0.001 < dropped.sum() / valid.sum() < 0.02
    both = valid & (frame.depth > 0)
    rel = (frame.depth[both] - clean.depth[both]) / clean.depth[both]
    assert 0.003 < rel.std() < 0.007
    assert frame.rgb.shape == (240, 320, 3) and frame.rgb.std() > 10  # texture and shading, not flat colour
    np.testing.assert_array_equal(frame.labels, clean.labels)
    out = dict()
    while "camera/info" not in out:
        out |= {t.path: m for t, m in sim.step()}
    info = out["camera/info"]
    assert (info.width, info.height) == (320, 240) and info.mount == sim.camera.mount
    assert out["camera/rgb"].stamp == info.stamp == out["camera/depth"].stamp == out["camera/labels_gt"].stamp


def test_sparse_rendering_matches_casting_every_pixel():
    from sim_bridge.worlds import make_world

    world = make_world("box", 0, size=20.0, interior_wall=True, mud=True)
    dense, sparse = Camera(CameraSettings(sparse=False)), Camera(CameraSettings())
    for x, y, yaw in ((-6.0, -6.0, 0.5), (3.0, 2.0, 2.5), (-1.0, 7.0, -1.2)):
        a, b = dense.render(world, base_matrix(x, y, 0.0, yaw), None), sparse.render(world, base_matrix(x, y, 0.0, yaw), None)
        assert (a.labels != b.labels).mean() < 1e-3
        np.testing.assert_allclose(a.depth, b.depth, atol=1e-3)
        # colour may only differ where a ray lands within float error of a texture cell boundary
        assert (np.abs(a.rgb.astype(int) - b.rgb.astype(int)).max(axis=2) > 2).mean() < 2e-3
