import numpy as np
import pytest

from schemas.classes import CLASS_ID
from sim_bridge.config import VehicleSettings
from sim_bridge.vehicle import Vehicle
from sim_bridge.worlds import make_world
from sim_bridge.worlds.builder import MeshBuilder

DT = 0.05


def drive(vehicle, v, w, seconds):
    states = []
    for _ in range(int(round(seconds / DT))):
        st = vehicle.step(v, w, DT)
        states.append((st.x, st.y, st.z, st.yaw, st.v, st.yaw_rate))
    return np.array(states)


def test_limits_speed_yaw_rate_acceleration_forward_only(box):
    vehicle = Vehicle(box, VehicleSettings(), -5.0, -5.0, 0.3)
    rng = np.random.default_rng(0)
    rows = []
    for _ in range(300):
        rows.append(drive(vehicle, rng.uniform(-5, 5), rng.uniform(-5, 5), DT)[0])
    rows = np.array(rows)
    v, w = rows[:, 4], rows[:, 5]
    assert v.min() >= 0 and v.max() <= 2.0 + 1e-12
    assert np.abs(w).max() <= np.radians(90) + 1e-12
    assert np.abs(np.diff(np.concatenate([[0], v]))).max() <= 2.5 * DT + 1e-12
    step = np.linalg.norm(np.diff(rows[:, :2], axis=0), axis=1)
    assert step.max() <= 2.0 * DT + 1e-9
    heading = np.array([np.cos(rows[1:, 3]), np.sin(rows[1:, 3])]).T
    moved = step > 1e-6
    # every move is along the heading (within the half-step turn), never backwards
    assert np.all(np.einsum("ij,ij->i", np.diff(rows[:, :2], axis=0)[moved], heading[moved]) > 0)


def test_wall_stops_the_vehicle_and_counts_one_collision(box):
    vehicle = Vehicle(box, VehicleSettings(), 5.0, 0.0, 0.0)
    states = drive(vehicle, 2.0, 0.0, 6.0)
    assert states[-1, 0] < 10.0 - 0.3 + 0.11 and states[-1, 0] > 9.0  # stopped at the wall, footprint outside it
    assert states[-1, 4] == 0.0
    assert vehicle.collisions == 1
    drive(vehicle, 2.0, 0.0, 2.0)  # pushing on is the same collision
    assert vehicle.collisions == 1
    drive(vehicle, 0.0, np.pi / 2, 1.0)  # turn left, follow the wall 2 m, turn right into it again
    drive(vehicle, 2.0, 0.0, 1.0)
    drive(vehicle, 0.0, -np.pi / 2, 1.0)
    drive(vehicle, 2.0, 0.0, 1.0)
    assert vehicle.collisions == 2


def ramp_world(slope_deg: float):
    builder = MeshBuilder()
    xs = np.linspace(-10, 20, 61)
    ys = np.linspace(-5, 5, 11)
    rise = np.tan(np.radians(slope_deg))
    builder.grid(xs, ys, lambda x, y: np.clip(x, 0, 10) * rise, lambda cx, cy: np.full(cx.shape, CLASS_ID["ground"]))
    return builder.build("ramp", (-5.0, 0.0, 0.0), 0, {"region": [-10, -5, 20, 5]})


def test_follows_terrain_height_up_a_ramp():
    world = ramp_world(10.0)
    vehicle = Vehicle(world, VehicleSettings(), -5.0, 0.0, 0.0)
    states = drive(vehicle, 2.0, 0.0, 10.0)
    x, z = states[:, 0], states[:, 2]
    np.testing.assert_allclose(z, np.clip(x, 0, 10) * np.tan(np.radians(10)), atol=1e-4)
    assert x[-1] > 12


def test_too_steep_a_ramp_blocks():
    vehicle = Vehicle(ramp_world(40.0), VehicleSettings(), -5.0, 0.0, 0.0)
    states = drive(vehicle, 2.0, 0.0, 8.0)
    assert states[-1, 0] < 0.5 and vehicle.collisions >= 1


def mud_or_ground(label: str):
    """The same box twice: a flat 4 x 4 m patch across the way, labelled mud or ground."""
    world = make_world("box", 0, size=20.0, mud=(-2.0, -4.0, 2.0, 4.0))
    if label == "ground":
        world.face_class[world.face_class == CLASS_ID["mud"]] = CLASS_ID["ground"]
    return world


@pytest.mark.parametrize("mode", ["stuck", "crawl"])
def test_mud_stalls_the_vehicle_where_ground_does_not(mode):
    settings = VehicleSettings(mud_mode=mode, stuck_duration_s=30.0)
    ends = {}
    for label in ("ground", "mud"):
        vehicle = Vehicle(mud_or_ground(label), settings, -6.0, 0.0, 0.0)
        states = drive(vehicle, 2.0, 0.0, 8.0)
        ends[label] = (states[-1, 0], vehicle.stuck_events, vehicle.collisions)
        if label == "mud":
            on_mud = (states[:, 0] > -2.0) & (states[:, 0] < 2.0)
            assert states[on_mud, 4][1:].max() <= 0.2 + 1e-9  # at most a crawl once on the patch
    assert ends["ground"][0] > 8.0 and ends["ground"][1] == 0  # drove across up to the far wall
    assert ends["mud"][0] < 0.0  # still on the patch after 8 s
    assert ends["mud"][2] == 0  # no collision: the LiDAR-flat patch simply holds it
    assert ends["mud"][1] == (1 if mode == "stuck" else 0)
