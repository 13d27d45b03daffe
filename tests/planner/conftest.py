from itertools import permutations
from pathlib import Path

import numpy as np
import pytest

TSPLIB = Path(__file__).resolve().parents[1] / "data" / "tsplib"


def brute_force(cost: np.ndarray) -> float:
    """Cheapest route 0 -> every node -> 0 (column 0 = cost of ending there), by enumeration."""
    n = len(cost) - 1
    perms = np.array(list(permutations(range(1, n + 1))), dtype=np.int64)
    total = cost[0, perms[:, 0]] + cost[perms[:, -1], 0]
    total += cost[perms[:, :-1], perms[:, 1:]].sum(axis=1)
    return float(total.min())


@pytest.fixture
def rng():
    return np.random.default_rng(1234)
