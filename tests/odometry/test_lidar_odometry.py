"""KISS-ICP odometry: sweeps from the simulator's spinning LiDAR, bad sweeps, health, reset, evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from app.mission.config import MissionConfig
from app.mission.variants import run_values
from app.odom import evaluate
from app.services import SERVICES, mission_services
from schemas import Header, NavGoal, PointCloud, Pose, PoseStamped, Vector3
from schemas.keys import LABELS_GT, LIDAR, ODOM, ODOM_RESET, POSE_GT, WHEEL_ODOM
from services.odometry.config import OdometryConfig
from services.odometry.core import BadSweep, register
from services.odometry.lidar_odometry import LidarOdometry, weakest_horizontal
from services.odometry.node import OdometryNode
from sge.bus import MemoryHub
from sim_bridge.config import SimConfig
from sim_bridge.sim import Simulator

KISS = OdometryConfig(source="kiss_icp")
MOUNT = Pose.planar(0.0, 0.0, 0.75).matrix()


def drive(world: str, seconds: float, rate_hz: float = 10.0):
    """Sweeps, wheel poses and true poses of the simulator driving to a few goals."""
    sim = Simulator(SimConfig(world=world, seed=0, explorable_volume=False, camera_enabled=False,
                              results_dir="/tmp/sge-odom-test", lidar={"rate_hz": rate_hz, "motion_distortion": True}))
    sweeps, wheel, truth, captured = [], {}, {}, []
    add_returns = sim.metrics.add_returns
    sim.metrics.add_returns = lambda w: (captured.append(w), add_returns(w))
    x, y, _ = sim.world.spawn
    goals = [(x + 6, y + 1), (x + 6, y + 7), (x, y + 4)]
    for step in range(int(seconds / sim.config.physics_dt)):
        if step % 100 == 0:
            gx, gy = goals[(step // 100) % len(goals)]
            sim.on_goal(NavGoal(goal_id=step, position=Vector3(x=gx, y=gy, z=sim.vehicle.state.z)))
        for topic, msg in sim.step():
            if topic is LIDAR:
                sweeps.append((msg, captured[-1]))
            elif topic is WHEEL_ODOM:
                wheel[round(msg.stamp, 3)] = msg.pose.matrix()
            elif topic is POSE_GT:
                truth[round(msg.stamp, 3)] = msg.pose.matrix()
    return sweeps, wheel, truth


@pytest.fixture(scope="module")
def indoor():
    return drive("indoor", 30.0)


def odom_eval(tmp_path, capsys, *options) -> dict[str, float]:
    """``sge odom eval`` on a short indoor mission; its last line as numbers."""
    out = tmp_path / "-".join(options or ["default"])
    assert evaluate.main(["--world", "indoor", "--seconds", "40", "--out", str(out), *options]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert (out / "trajectory.png").is_file()
    return {k: float(v) for k, v in (item.split("=") for item in last.split())}


def test_kiss_icp_follows_the_robot_through_a_mission(tmp_path, capsys):
    scores = odom_eval(tmp_path, capsys)
    assert set(scores) == {"ate_rmse_pct", "drift_pct", "rte_pct", "ms_p50"}
    assert scores["ate_rmse_pct"] < 3.0 and scores["drift_pct"] < 3.0, scores  # the benchmark's goal: 0.5 %


def test_deskewing_beats_registering_distorted_sweeps_as_they_are(tmp_path, capsys):
    deskewed = odom_eval(tmp_path, capsys)["ate_rmse_pct"]
    assert deskewed < odom_eval(tmp_path, capsys, "--no-deskew")["ate_rmse_pct"]


def test_ground_truth_registration_puts_every_point_where_the_ray_hit(indoor):
    sweeps, _, truth = indoor
    scan, world = sweeps[40]
    stamps = np.array(sorted(t for t in truth if scan.stamp - 0.11 <= t <= scan.stamp + 0.11))
    registered = register(scan, stamps, [Pose.from_matrix(truth[round(t, 3)]) for t in stamps])
    assert np.abs(registered.xyz - world).max() < 0.01
    assert registered.stamp == pytest.approx(scan.stamp + float(scan.time.max()))


def sweep(stamp=1.0, n=500, xyz=None, time=None) -> PointCloud:
    rng = np.random.default_rng(0)
    if xyz is None:
        xyz = rng.uniform(-10, 10, (n, 3)).astype(np.float32)
    if time is None:
        time = np.linspace(0, 0.1, len(xyz), dtype=np.float32)
    return PointCloud(header=Header(stamp=stamp), xyz=xyz, time=time, sensor_pose=Pose.planar(0, 0, 0.75))


@pytest.mark.parametrize("bad, reason", [
    (sweep(xyz=np.zeros((0, 3), np.float32), time=np.zeros(0, np.float32)), "empty"),
    (sweep(xyz=np.full((500, 3), np.nan, np.float32)), "too_few_points"),
    (sweep(xyz=np.full((500, 3), 500.0, np.float32)), "too_few_points"),  # beyond range
    (sweep(xyz=np.full((500, 3), 1e30, np.float32)), "too_few_points"),  # absurd coordinates
    (sweep(time=np.full(500, 0.05, np.float32)), "constant_time"),  # kiss_icp 1.3.0 aborts on it
    (sweep(n=20), "too_few_points"),
    (PointCloud(header=Header(stamp=1.0), xyz=np.ones((500, 3), np.float32)), "no_point_times"),
    (sweep(time=np.linspace(0, 0.1, 499, dtype=np.float32)), "bad_point_times"),  # not one per point
    (sweep(time=np.full(500, np.nan, np.float32)), "bad_point_times"),
    (sweep(time=np.linspace(0, 1e9, 500, dtype=np.float32)), "bad_point_times"),  # would end every later sweep
])
def test_a_bad_sweep_is_dropped_counted_and_leaves_the_estimate(bad, reason, indoor):
    hub = MemoryHub()
    node = OdometryNode(hub.bus(), KISS.model_copy(update={"wheel_prior": False}))
    out = []
    hub.bus().subscribe(ODOM, out.append)
    feed = hub.bus()
    good = indoor[0][0][0]
    feed.publish(LIDAR, good)
    hub.drain()
    before = node.lidar.last
    feed.publish(LIDAR, bad)
    hub.drain()
    assert node.counters[f"dropped.{reason}"] == 1 and node.lidar.last is before and len(out) == 1
    feed.publish(LIDAR, indoor[0][1][0])
    hub.drain()
    assert len(out) == 2  # still running


@pytest.mark.parametrize("times", [np.linspace(0, 0.1, 499), np.full(500, np.nan), np.linspace(-5.0, -4.9, 500)])
def test_ground_truth_source_drops_a_sweep_with_bad_times(times):
    hub = MemoryHub()
    node = OdometryNode(hub.bus(), OdometryConfig())
    feed = hub.bus()
    for t in (0.9, 1.0, 1.1, 1.2):
        feed.publish(POSE_GT, PoseStamped(header=Header(stamp=t), pose=Pose.planar(t, 0.0)))
    feed.publish(LIDAR, sweep(time=times.astype(np.float32)))
    hub.drain()
    dropped = {k: v for k, v in node.counters.items() if k.startswith("dropped.")}
    assert dropped in ({"dropped.bad_point_times": 1}, {"dropped.stale_pose": 1}), dropped


def test_old_and_repeated_sweeps_are_dropped(indoor):
    odometry = LidarOdometry(KISS)
    first, second = indoor[0][5][0], indoor[0][6][0]
    odometry.register(second.stamp, second.xyz, second.time, MOUNT)
    for scan in (second, first):
        with pytest.raises(BadSweep) as e:
            odometry.register(scan.stamp, scan.xyz, scan.time, MOUNT)
        assert e.value.reason == "old_stamp"


def test_the_ground_seen_before_holds_the_height_on_a_hilly_trail():
    sweeps, wheel, truth = drive("forest_trail", 15.0)
    errors = {}
    for cell in (1.0, None):
        odometry, last, heights = LidarOdometry(KISS.model_copy(update={"ground_cell_m": cell})), None, []
        for scan, _ in sweeps:
            end = round(scan.stamp + 0.1, 3)
            prior = np.linalg.inv(wheel[last]) @ wheel[end] if last is not None else None
            estimate = odometry.register(scan.stamp, scan.xyz, scan.time, MOUNT, prior)
            heights.append((estimate.odom_T_base[2, 3], truth[end][2, 3]))
            last = end
        h = np.array(heights) - heights[0]
        errors[cell] = np.abs(h[:, 0] - h[:, 1]).max()
        climbed = np.ptp(h[:, 1])
    assert climbed > 0.4 and errors[1.0] < 0.1 and errors[None] > 2 * errors[1.0], (climbed, errors)


def test_a_straight_corridor_is_degenerate_along_its_axis_and_a_room_is_not():
    rng = np.random.default_rng(1)
    along = rng.uniform(-20, 20, 2000)
    up = rng.uniform(0, 2.5, 2000)
    corridor = np.column_stack([along, np.where(rng.random(2000) < 0.5, -1.5, 1.5), up])
    side = rng.uniform(-5, 5, 2000)
    wall = rng.integers(0, 4, 2000)
    room = np.column_stack([np.where(wall == 0, -5, np.where(wall == 1, 5, side)),
                            np.where(wall == 2, -5, np.where(wall == 3, 5, side)), up])
    ratio = KISS.health.degenerate_ratio
    assert weakest_horizontal(corridor) < ratio < weakest_horizontal(room)


def test_reset_restarts_the_estimate_from_the_given_pose(indoor):
    hub = MemoryHub()
    OdometryNode(hub.bus(), KISS.model_copy(update={"wheel_prior": False}))
    out = []
    hub.bus().subscribe(ODOM, out.append)
    feed = hub.bus()
    for scan, _ in indoor[0][:3]:
        feed.publish(LIDAR, scan)
        hub.drain()
    feed.publish(ODOM_RESET, PoseStamped(header=Header(stamp=0.3), pose=Pose.planar(100.0, -50.0, 2.0, 1.0)))
    feed.publish(LIDAR, indoor[0][3][0])
    hub.drain()
    assert np.allclose(out[-1].pose.position.array(), [100.0, -50.0, 2.0]) and out[-1].pose.yaw == pytest.approx(1.0)


def test_no_service_subscribes_to_ground_truth_with_kiss_icp_odometry(tmp_path):
    mission = MissionConfig(odometry="kiss_icp", segmentation="model", lockstep="off")
    hub = MemoryHub()
    readers = {}
    for name in mission_services(mission.planner):
        if SERVICES[name].drives_clock:
            continue
        spec, bus = SERVICES[name], hub.bus()
        values = {**run_values(mission, spec, tmp_path, stepped=True), **spec.virtual_time}
        spec.node_class(bus, spec.config_class.load(None, **values))
        readers[bus] = name
    truth = {POSE_GT.key(hub.robot), LABELS_GT.key(hub.robot)}
    reading = {readers[s.owner] for s in hub._subs if s.pattern in truth and s.owner in readers}
    assert not reading, reading


def test_odom_eval_on_kitti_format_scans_in_another_sensor_frame(tmp_path, indoor, capsys):
    sweeps, _, truth = indoor
    camera_T_lidar = np.array([[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0], [0, 0, 0, 1]], float)  # KITTI-like
    scans = tmp_path / "velodyne"
    scans.mkdir()
    in_camera, in_lidar = [], []
    for i, (scan, _) in enumerate(sweeps):
        xyz = scan.xyz.astype(np.float32)
        np.column_stack([xyz, np.ones(len(xyz), np.float32)]).astype(np.float32).tofile(scans / f"{i:06d}.bin")
        lidar = truth[round(scan.stamp + 0.1, 3)] @ MOUNT
        in_camera.append((np.linalg.inv(camera_T_lidar) @ lidar @ camera_T_lidar)[:3].ravel())
        in_lidar.append(lidar[:3].ravel())
    scores = {}
    for frame, rows in (("camera", in_camera), ("lidar", in_lidar)):
        np.savetxt(tmp_path / f"{frame}.txt", rows)
        assert evaluate.main(["--scans", str(scans), "--poses", str(tmp_path / f"{frame}.txt"),
                              "--sensor-height", "0.75", "--out", str(tmp_path / frame)]) == 0
        last = capsys.readouterr().out.strip().splitlines()[-1]
        scores[frame] = dict(item.split("=") for item in last.split())
    assert set(scores["camera"]) == {"ate_rmse_pct", "drift_pct", "rte_pct", "ms_p50"}
    # the poses' frame changes nothing: the relative motions are compared
    for key in ("ate_rmse_pct", "drift_pct", "rte_pct"):
        assert float(scores["camera"][key]) == pytest.approx(float(scores["lidar"][key]), abs=0.01), key
    assert float(scores["camera"]["ate_rmse_pct"]) < 3.0 and (tmp_path / "camera" / "trajectory.png").is_file()


def test_odom_eval_refuses_a_corrupt_scan_folder(tmp_path, capsys):
    (tmp_path / "000000.bin").write_bytes(b"\x00" * 7)
    assert evaluate.main(["--scans", str(tmp_path), "--out", str(tmp_path / "out")]) == 2
    assert "not x, y, z, intensity rows" in capsys.readouterr().out


def test_a_sweep_of_bare_ground_moves_by_the_prior_and_says_few_points(indoor):
    odometry = LidarOdometry(KISS)
    first = indoor[0][0][0]
    odometry.register(first.stamp, first.xyz, first.time, MOUNT)
    rng = np.random.default_rng(2)
    ground = np.column_stack([rng.uniform(-8, 8, (3000, 2)), np.full(3000, -0.75)]).astype(np.float32)
    step = Pose.planar(0.3, 0.0).matrix()
    estimate = odometry.register(first.stamp + 0.1, ground, np.linspace(0, 0.099, 3000), MOUNT, prior=step)
    assert "few_points" in estimate.flags
    np.testing.assert_allclose(estimate.odom_T_base[:3, 3], [0.3, 0.0, 0.0], atol=1e-6)


def test_a_jump_further_than_the_vehicle_drives_is_flagged(indoor):
    odometry = LidarOdometry(KISS)
    first, second = indoor[0][0][0], indoor[0][1][0]
    odometry.register(first.stamp, first.xyz, first.time, MOUNT)
    estimate = odometry.register(second.stamp, second.xyz, second.time, MOUNT, prior=Pose.planar(25.0, 0.0).matrix())
    assert "jump" in estimate.flags and "wheel_prior" in estimate.flags
