"""Compiled local search on the solver's result: 2-opt and Or-opt, then seeded double-bridge kicks.

The route is ``0 -> order... -> 0`` on the solver's integer matrix, so the fixed start (the robot)
and the cost of ending (column 0: zero for an open path, a return cost, or a closed tour) are kept
exactly: node 0 never moves and every move is priced on the real arcs. Reversed segments are priced
with forward and backward prefix sums, so an asymmetric matrix is handled too.

Descent: first improvement over neighbour lists (the ``k`` cheapest arcs out of each node). Kicks:
an iterated local search; each kick is a double bridge on a copy of the best route, the descent
runs, and the result is kept only when strictly cheaper. The kicks draw from a xorshift generator
seeded by the caller, so a fixed number of kicks gives the same route every time.
"""

from __future__ import annotations

import numba as nb
import numpy as np

_CHUNK_KICKS = 1  # kicks per compiled call between two looks at the clock
_BRIDGE_SPAN = 30  # the longest segment a kick moves


@nb.njit(cache=True)
def _prefix(cost, route, fwd, bwd):
    fwd[0] = 0
    bwd[0] = 0
    for t in range(len(route) - 1):
        fwd[t + 1] = fwd[t] + cost[route[t], route[t + 1]]
        bwd[t + 1] = bwd[t] + cost[route[t + 1], route[t]]


@nb.njit(cache=True)
def _positions(route, pos):
    for t in range(1, len(route) - 1):
        pos[route[t]] = t


@nb.njit(cache=True)
def _reverse(route, i, j):
    while i < j:
        route[i], route[j] = route[j], route[i]
        i += 1
        j -= 1


@nb.njit(cache=True)
def _try_two_opt(cost, neighbours, route, pos, fwd, bwd):
    """Apply the first improving reversal of route[i..j] found; True when one was applied."""
    n = len(route) - 2
    for s in range(n + 1):
        p = route[s]
        for b in neighbours[p]:
            j = pos[b]
            if j > s + 1:  # reverse [s+1, j]: new arcs p -> b and route[s+1] -> route[j+1]
                i = s + 1
            elif j < s - 1 and j >= 1:  # reverse [j+1, s]: new arcs b -> p and route[j+1] -> route[s+1]
                i, j = j + 1, s
            else:
                continue
            old = cost[route[i - 1], route[i]] + fwd[j] - fwd[i] + cost[route[j], route[j + 1]]
            new = cost[route[i - 1], route[j]] + bwd[j] - bwd[i] + cost[route[i], route[j + 1]]
            if new < old:
                _reverse(route, i, j)
                return True
    return False


@nb.njit(cache=True)
def _move_segment(route, i, length, k, flip):
    """Move route[i:i+length] to between route[k] and route[k+1] (k outside the segment)."""
    segment = route[i:i + length].copy()
    if flip:
        segment = segment[::-1].copy()
    rest = np.concatenate((route[:i], route[i + length:]))
    at = k + 1 if k < i else k + 1 - length
    route[:] = np.concatenate((rest[:at], segment, rest[at:]))


@nb.njit(cache=True)
def _try_or_opt(cost, neighbours, route, pos, fwd, bwd):
    """Apply the first improving move of a 1-3 node segment (either way round); True when applied."""
    n = len(route) - 2
    for length in range(1, 4):
        for i in range(1, n - length + 2):
            e = i + length - 1
            first, last = route[i], route[e]
            gain = cost[route[i - 1], first] + cost[last, route[e + 1]] - cost[route[i - 1], route[e + 1]]
            inner_fwd, inner_bwd = fwd[e] - fwd[i], bwd[e] - bwd[i]
            for end in range(2):
                node = first if end == 0 else last
                for b in neighbours[node]:
                    pb = pos[b]
                    for k in (pb, pb - 1):  # b just before or just after the segment
                        if k >= i - 1 and k <= e:
                            continue
                        p, q = route[k], route[k + 1]
                        base = cost[p, q]
                        keep = cost[p, first] + inner_fwd + cost[last, q] - base
                        flip = cost[p, last] + inner_bwd + cost[first, q] - base
                        if keep - inner_fwd < gain and keep <= flip:
                            _move_segment(route, i, length, k, False)
                            return True
                        if flip - inner_fwd < gain:
                            _move_segment(route, i, length, k, True)
                            return True
    return False


@nb.njit(cache=True)
def _descend(cost, neighbours, route, pos, fwd, bwd):
    while True:
        _positions(route, pos)
        _prefix(cost, route, fwd, bwd)
        if _try_two_opt(cost, neighbours, route, pos, fwd, bwd):
            continue
        if not _try_or_opt(cost, neighbours, route, pos, fwd, bwd):
            break
    return fwd[len(route) - 1]


@nb.njit(cache=True)
def _xorshift(state):
    x = state[0]
    x ^= (x << np.uint64(13)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    x ^= x >> np.uint64(7)
    x ^= (x << np.uint64(17)) & np.uint64(0xFFFFFFFFFFFFFFFF)
    state[0] = x
    return x


@nb.njit(cache=True)
def _double_bridge(route, state):
    """A B C D -> A C B D on the visited part route[1:-1], with B and C short and next to each other:
    a local change that the descent does not simply undo, and cheap to repair."""
    n = len(route) - 2
    span = min(_BRIDGE_SPAN, (n - 1) // 2)
    a = np.int64(_xorshift(state) % np.uint64(n - 2 * span)) + 1
    b = a + 1 + np.int64(_xorshift(state) % np.uint64(span))
    c = b + 1 + np.int64(_xorshift(state) % np.uint64(span))
    route[a:c] = np.concatenate((route[b:c], route[a:b]))


@nb.njit(cache=True)
def _kicks(cost, neighbours, best, best_cost, count, state):
    """``count`` kicks from ``best`` (updated in place); returns the best cost."""
    pos = np.zeros(len(cost), dtype=np.int64)
    fwd = np.zeros(len(best), dtype=np.int64)
    bwd = np.zeros(len(best), dtype=np.int64)
    trial = best.copy()
    for _ in range(count):
        trial[:] = best
        _double_bridge(trial, state)
        trial_cost = _descend(cost, neighbours, trial, pos, fwd, bwd)
        if trial_cost < best_cost:
            best[:] = trial
            best_cost = trial_cost
    return best_cost


@nb.njit(cache=True)
def _local_search(cost, neighbours, route):
    pos = np.zeros(len(cost), dtype=np.int64)
    fwd = np.zeros(len(route), dtype=np.int64)
    bwd = np.zeros(len(route), dtype=np.int64)
    return _descend(cost, neighbours, route, pos, fwd, bwd)


def neighbour_lists(cost: np.ndarray, k: int) -> np.ndarray:
    """The ``k`` cheapest successors of each node (never itself, never node 0: it cannot move)."""
    n = len(cost) - 1
    k = max(1, min(k, n - 1))
    out_arcs = cost[:, 1:].astype(float)
    out_arcs[np.arange(1, n + 1), np.arange(n)] = np.inf
    return (np.argsort(out_arcs, axis=1, kind="stable")[:, :k] + 1).astype(np.int64)


def polish(cost: np.ndarray, order, neighbours: int = 12, kicks: int | None = None,
           deadline=None, seed: int = 0) -> np.ndarray:
    """A route never worse than ``order``: descent, then kicks until ``kicks`` are done or ``deadline()``.

    ``deadline`` is a callable that says when time is up (checked every few kicks); with ``kicks``
    set and no deadline the result depends on the inputs and the seed only.
    """
    cost = np.ascontiguousarray(cost, dtype=np.int64)
    order = np.asarray(order, dtype=np.int64)
    if len(order) < 4:
        return order.copy()
    route = np.concatenate(([0], order, [0])).astype(np.int64)
    lists = neighbour_lists(cost, neighbours)
    best_cost = _local_search(cost, lists, route)
    state = np.array([(seed * 0x9E3779B97F4A7C15 & 0xFFFFFFFFFFFFFFFF) | 1], dtype=np.uint64)
    done = 0
    while (kicks is None or done < kicks) and not (deadline is not None and deadline()):
        count = _CHUNK_KICKS if kicks is None else min(_CHUNK_KICKS, kicks - done)
        best_cost = _kicks(cost, lists, route, best_cost, count, state)
        done += count
    return route[1:-1].copy()


def warm_up() -> None:
    """Compile (or load from the cache) before the first real solve needs it."""
    rng = np.random.default_rng(0)
    points = rng.uniform(0, 100, (8, 2))
    cost = np.rint(np.linalg.norm(points[:, None] - points[None], axis=-1)).astype(np.int64)
    polish(cost, np.arange(1, 8), kicks=2)

