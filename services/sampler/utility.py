"""The per-pixel utility U(i) of eq. (1), in float32, with the per-pixel loops in kernels.py (numba).

Conventions (the reference in tests/sampler/reference.py follows the same ones):
- k_i counts the traversable pixels among the 8 neighbours; neighbours outside the image count as
  not traversable.
- D is a 3x3 chamfer (grassfire) distance, the paper's quasi-Euclidean distance: the shortest
  8-connected path with the steps of ``config.distance_metric`` (``STEPS``) along rows/columns and
  diagonally, summed in fixed point (``fixed_point``). A pixel of the class itself has D = 0; an
  absent class adds no term.
- Obstacle classes each get their own transform: sum_j c_bj / D_ij^2 is not a function of the
  distance to their union. Interest classes share one transform: D_l is the distance to the nearest
  pixel of any of them.
- Depth is valid in [z_min, z_max]; 0, NaN, inf or out of range gives U = 0 for every role.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from functools import cached_property, lru_cache

import cv2
import numpy as np

from services.sampler import kernels
from services.sampler.config import DistanceMetric, SamplerConfig

LABEL_IDS = 256
MIN_EXP_ARG = -87.0  # below it e^x is under float32's smallest normal: 0 to float precision
STEPS: dict[DistanceMetric, tuple[float, float]] = {  # (along a row or column, diagonal), in pixels
    "opencv_l2": (float(np.float32(0.955)), float(np.float32(1.3693))),  # OpenCV's DIST_L2 3x3 mask
    "quasi_euclidean": (1.0, math.sqrt(2.0)),
}


@dataclass(frozen=True)
class RoleTable:
    """The role configuration resolved against one label image's class name table (per id)."""

    traversable: np.ndarray  # (256,) uint8, 1 for traversable ids
    c_a: np.ndarray  # (256,) float32, c_a of traversable ids
    base: np.ndarray  # (256,) float32, fixed utility of non-traversable ids (baseline, interest)
    code: np.ndarray  # (256,) float32, base, or -1 for traversable ids (kernels.fixed_terms)
    interest_ids: tuple[int, ...]  # every object-of-interest id
    obstacles: tuple[tuple[tuple[int, ...], float], ...]  # (ids of one obstacle class, its c_b)
    hazard: np.ndarray  # (256,) bool, ids of ``hazards`` (services.sampler.approach, .hazards)
    unknown: tuple[str, ...]  # names in the table with no configured role
    n_classes: int
    draws_goals: np.ndarray  # (256,) uint8, 1 for traversable and object-of-interest ids
    ignored_id: int | None  # an id with no part in U (stands for a doubtful pixel), None if there is none

    @cached_property
    def single_c_a(self) -> float | None:
        values = np.unique(self.c_a[self.traversable.astype(bool)])
        return float(values[0]) if len(values) == 1 else None


def role_table(classes: list[str] | tuple[str, ...], config: SamplerConfig) -> RoleTable:
    """Ids beyond the name table, and names without a role, get ``config.unknown_class_role``."""
    traversable = np.zeros(LABEL_IDS, np.uint8)
    c_a = np.zeros(LABEL_IDS, np.float32)
    base = np.zeros(LABEL_IDS, np.float32)
    interest, unknown = [], []
    obstacle_ids: dict[str, list[int]] = {}
    obstacle_c_b: dict[str, float] = {}
    for i in range(LABEL_IDS):
        name = classes[i] if i < len(classes) else "<beyond the class table>"
        role = config.roles.get(name) if i < len(classes) else None
        if role is None:
            role = config.unknown_class_role
            if i < len(classes):
                unknown.append(name)
        if role.role == "traversable":
            traversable[i] = 1
            c_a[i] = config.c_a if role.c_a is None else role.c_a
        elif role.role == "baseline":
            base[i] = config.baseline_value if role.value is None else role.value
        elif role.role == "interest":
            base[i] = 0.0 if role.value is None else role.value
        elif role.role == "obstacle":
            obstacle_ids.setdefault(name, []).append(i)
            obstacle_c_b[name] = config.c_b_scale * (config.c_b if role.c_b is None else role.c_b)
        if role.is_interest:
            interest.append(i)
    obstacles = tuple((tuple(ids), obstacle_c_b[name]) for name, ids in obstacle_ids.items())
    code = np.where(traversable > 0, np.float32(-1.0), base)
    hazard = np.zeros(LABEL_IDS, bool)
    hazard[[i for i, name in enumerate(classes) if name in config.hazards]] = True
    draws_goals = traversable.copy()
    draws_goals[list(interest)] = 1
    obstacle = np.zeros(LABEL_IDS, bool)
    obstacle[[i for ids, _ in obstacles for i in ids]] = True
    ignored = np.flatnonzero((draws_goals == 0) & (base == 0) & ~obstacle & ~hazard)
    return RoleTable(traversable, c_a, base, code, tuple(interest), obstacles, hazard, tuple(dict.fromkeys(unknown)),
                     len(classes), draws_goals, int(ignored[0]) if len(ignored) else None)


def valid_depth(depth: np.ndarray, z_min: float, z_max: float) -> np.ndarray:
    """uint8 mask, 255 where z_min <= depth <= z_max (NaN and inf fall outside)."""
    return cv2.inRange(depth, float(z_min), float(z_max))


def fixed_point(height: int, width: int, metric: DistanceMetric) -> tuple[int, np.int32, np.int32]:
    """Fraction bits (up to 20) and the metric's two steps in them; every distance in the image stays
    below kernels.INF: a shortest path has at most max(H, W) steps, none longer than the diagonal one
    (taken rounded up to hundredths)."""
    axial, diagonal = STEPS[metric]
    longest = math.ceil(diagonal * 100) / 100
    shift = min(20, 30 - (int(max(height, width) * longest) + 1).bit_length())
    return shift, np.int32(round(axial * 2**shift)), np.int32(round(diagonal * 2**shift))


@lru_cache(maxsize=8)
def exp_tables(c_c: float, shift: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """e^(1 - c_c D) for D = v / 2^shift as ta[v >> shift] tb[middle bits of v] tc[low bits of v].

    ta is 0 from the first whole pixel whose bucket reaches below MIN_EXP_ARG, so a product is 0 or
    at least e^MIN_EXP_ARG: never a (slow) denormal.
    """
    whole = np.arange((kernels.INF >> shift) + 1, dtype=np.float64)
    ta = np.where(1 - c_c * (whole + 1) >= MIN_EXP_ARG, np.exp(1 - c_c * whole), 0.0)
    tb = np.exp(-c_c * np.arange(1 << (shift - kernels.LO_BITS)) * 2.0 ** (kernels.LO_BITS - shift))
    tc = np.exp(-c_c * np.arange(1 << kernels.LO_BITS) * 2.0**-shift)
    return ta, tb, tc


class _Scratch(threading.local):
    """Buffers reused across frames of one size (fresh ones of several MB cost page faults per frame)."""

    shape: tuple[int, int] = (0, 0)

    def get(self, height: int, width: int) -> _Scratch:
        if self.shape != (height, width):
            self.shape = (height, width)
            self.dist = np.empty((height + 2, width + 2), np.int32)
            self.trav = np.zeros((height + 2, width + 2), np.uint8)  # the border stays 0: outside
            self.acc = np.empty((height, width), np.float32)
        return self


_scratch = _Scratch()


def distance_to(target: np.ndarray, metric: DistanceMetric) -> np.ndarray:
    """The kernels' chamfer distance (float64) from every pixel to the nearest nonzero pixel of
    ``target``; inf where there is none."""
    height, width = target.shape
    shift, axial, diagonal = fixed_point(height, width, metric)
    d = _scratch.get(height, width).dist
    kernels.chamfer(d, (target != 0).view(np.uint8), np.ones(1, np.uint8), axial, diagonal)
    d = d[1:-1, 1:-1]
    return np.where(d < kernels.INF, d * 2.0**-shift, np.inf)


def utility(
    labels: np.ndarray,
    depth: np.ndarray,
    table: RoleTable,
    config: SamplerConfig,
    z_range: tuple[float, float],
) -> np.ndarray:
    """U(i) for every pixel, float32, shape of ``labels``.

    One pass for the fixed utilities, where the drive pixels are and c_a k_i there; one for the rows
    where the classes with a distance term start; then the other terms of eq. (1) on the drive rows,
    each distance transform only on the rows that span its class and the drive pixels.
    """
    height, width = labels.shape
    work = _scratch.get(height, width)
    out = np.empty((height, width), np.float32)
    drive_cols = np.empty((height, 2), np.int64)
    z_min, z_max = float(z_range[0]), float(z_range[1])  # float64: compared as numpy compares
    single = table.single_c_a
    c_a = table.c_a if single is None else np.array([single], np.float32)
    kernels.fixed_terms(labels, depth, z_min, z_max, table.code, c_a, single is None, out, work.trav, drive_cols,
                        work.acc)
    drive = np.flatnonzero(drive_cols[:, 0] <= drive_cols[:, 1])
    if len(drive) == 0:
        return out
    top, bottom = int(drive[0]), int(drive[-1])

    # - sum_j c_bj / D_ij^2 for the obstacle classes in view, then + e^(1 - c_c D_l) if an object of
    # interest is (c_b 0 marks the interest set).
    shift, axial, diagonal = fixed_point(height, width, config.distance_metric)
    terms = [(ids, np.float32(c_b)) for ids, c_b in table.obstacles if c_b != 0]
    terms += [(table.interest_ids, np.float32(0.0))] if table.interest_ids else []
    first_row = np.full(LABEL_IDS, -1, np.int64)
    kernels.first_rows(labels, np.unique(np.array([i for ids, _ in terms for i in ids], np.uint8)), first_row)
    for ids, c_b in terms:
        rows = first_row[list(ids)]
        if rows.max() >= 0:  # in view
            kernels.distance_terms(work.dist, labels, np.array(ids, np.uint8), min(top, int(rows[rows >= 0].min())),
                                   top, drive_cols, c_b,
                                   exp_tables(float(config.c_c), shift), axial, diagonal, np.float32(2.0**-shift),
                                   work.acc)

    kernels.depth_term(depth, work.trav, drive_cols, top, bottom, z_min, z_max, np.float32(config.c_d), work.acc, out)
    return out


def uniform(labels: np.ndarray, depth: np.ndarray, table: RoleTable, z_range: tuple[float, float]) -> np.ndarray:
    """The benchmark baseline: 1 on every traversable pixel with valid depth."""
    traversable = cv2.LUT(labels, table.traversable)
    return cv2.copyTo(traversable, valid_depth(depth, *z_range)).astype(np.float32)
