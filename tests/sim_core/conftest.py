import numpy as np
import pytest
import trimesh

from schemas.classes import CLASS_ID
from sim_bridge.config import SimConfig
from sim_bridge.world import World
from sim_bridge.worlds import make_world


@pytest.fixture
def box():
    """20 m square, 2 m walls; inner wall faces at x, y = ±10."""
    return make_world("box", 0, size=20.0)


def sim_config(tmp_path, **values) -> SimConfig:
    """Fast defaults for tests: no camera, no ground-truth volume, results in tmp_path."""
    base = {"explorable_volume": False, "camera_enabled": False, "results_dir": str(tmp_path / "results"),
            "cache_dir": str(tmp_path / "cache")}
    return SimConfig(**(base | values))


def plates(*specs) -> World:
    """Vertical plates (x, y0, y1, z0, z1, class) facing along x; a world with nothing else."""
    meshes, classes = [], []
    for x, y0, y1, z0, z1, cls in specs:
        v = np.array([[x, y0, z0], [x, y1, z0], [x, y1, z1], [x, y0, z1]], float)
        meshes.append(trimesh.Trimesh(v, [[0, 1, 2], [0, 2, 3]], process=False))
        classes += [CLASS_ID[cls]] * 2
    return World("plates", trimesh.util.concatenate(meshes), np.array(classes))


def walled_world(rooms=(), size: float = 20.0) -> World:
    """A flat square inside walls, plus closed square rooms (xmin, ymin, xmax, ymax) with no door."""
    from sim_bridge.worlds.builder import MeshBuilder

    half = size / 2
    b = MeshBuilder()
    xs = np.linspace(-half, half, 21)
    b.grid(xs, xs, lambda x, y: np.zeros_like(x), lambda cx, cy: np.full(cx.shape, CLASS_ID["ground"]))
    corners = [(-half, -half), (half, -half), (half, half), (-half, half)]
    for room in [corners] + [[(x0, y0), (x1, y0), (x1, y1), (x0, y1)] for x0, y0, x1, y1 in rooms]:
        for a, c in zip(room, room[1:] + room[:1], strict=True):
            b.wall(a, c, 0.2, 0.0, 2.0)
    return b.build("walled", (-5.0, -5.0, 0.0), 0, {"region": [-half, -half, half, half]})
