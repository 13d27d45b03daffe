from functools import cache
from pathlib import Path

import pytest

from sim_bridge.worlds import make_world

MESHES = Path(__file__).resolve().parents[1] / "data" / "meshes"


@cache
def built(name: str, seed: int = 0):
    return make_world(name, seed=seed)


@pytest.fixture
def meshes() -> Path:
    return MESHES
