"""The LiDAR sweep along the vehicle's motion, the base's wheel odometry, goals in the odometry frame."""

import numpy as np
import pytest

from schemas import Header, NavGoal, Odometry, Pose, Vector3
from schemas.keys import LIDAR, WHEEL_ODOM
from sim_bridge.config import LidarSettings, WheelOdometrySettings
from sim_bridge.sensors import Lidar, base_matrix
from sim_bridge.sim import Simulator
from sim_bridge.track import Track, WheelOdometer

from .conftest import sim_config


def test_each_column_of_a_sweep_is_cast_from_its_own_pose(box):
    lidar = Lidar(LidarSettings())
    times = lidar.column_time.astype(float)
    track = np.column_stack([2.0 * times, np.zeros_like(times), np.zeros_like(times), np.pi / 2 * times])
    scan = lidar.sweep(box, track, None)
    column = scan.ray // lidar.beams
    for k in np.linspace(0, len(scan.points) - 1, 50).astype(int):
        world_T_lidar = base_matrix(*track[column[k]]) @ lidar.mount.matrix()
        expected = world_T_lidar[:3, :3] @ scan.points[k] + world_T_lidar[:3, 3]
        np.testing.assert_allclose(scan.world[k], expected, atol=1e-4)
    still = lidar.scan(box, base_matrix(*track[0]), None)
    first, last = column == 0, column == column.max()
    assert np.abs(scan.world[first] - still.world[still.ray // lidar.beams == 0]).max() < 1e-4  # the start pose
    assert len(scan.world[last]) == len(still.world[still.ray // lidar.beams == column.max()])
    assert np.abs(scan.world[last] - still.world[still.ray // lidar.beams == column.max()]).max() > 0.05  # moved on


def test_track_interpolates_through_a_wrap_of_the_heading():
    track = Track()
    track.add(0.0, 0.0, 0.0, 0.0, np.pi - 0.1)
    track.add(0.1, 1.0, 0.0, 0.0, -np.pi + 0.1)
    x, _, _, yaw = track.at(np.array([0.05]))[0]
    assert x == pytest.approx(0.5) and np.cos(yaw) == pytest.approx(-1.0)


def test_wheel_odometry_reads_long_by_its_scale_error():
    settings = WheelOdometrySettings(scale_error=0.02, slip_sigma=0.0, yaw_sigma_deg=0.0)
    wheel = WheelOdometer(settings, np.random.default_rng(0), 0.0, 0.0, 0.0, 0.0)
    for i in range(101):
        pose = wheel.step(0.1 * i, 0.0, 0.0, 0.0)
    assert pose[0] == pytest.approx(10.2) and pose[1] == pytest.approx(0.0)


def test_distorted_sweeps_and_wheel_odometry_from_the_simulator(tmp_path):
    sim = Simulator(sim_config(tmp_path, world="box", lidar={"motion_distortion": True, "rate_hz": 10.0}))
    out = [item for _ in range(5) for item in sim.step()]
    sweeps = [m for t, m in out if t is LIDAR]
    assert [s.stamp for s in sweeps] == pytest.approx([0.1 * k for k in range(len(sweeps))])  # at their start
    assert sweeps[0].time is not None and 0.09 < sweeps[0].time.max() < 0.1
    assert len([m for t, m in out if t is WHEEL_ODOM]) == 5


def test_goals_in_the_odometry_frame_are_moved_by_the_estimates_error(tmp_path):
    sim = Simulator(sim_config(tmp_path, world="box", odometry_frame=True))
    sim.step()
    st = sim.vehicle.state
    # the estimate puts the robot 1 m further along x than it is
    sim.on_odometry(Odometry(header=Header(stamp=sim.time), pose=Pose.planar(st.x + 1.0, st.y, st.z, st.yaw)))
    sim.on_goal(NavGoal(goal_id=1, position=Vector3(x=st.x + 5.0, y=st.y, z=st.z)))
    assert sim.nav.goal.msg.position.x == pytest.approx(st.x + 4.0)
