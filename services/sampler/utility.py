"""The per-pixel utility U(i) of eq. (1), vectorised with OpenCV on float32.

Conventions (the reference in tests/sampler/reference.py follows the same ones):
- k_i counts the traversable pixels among the 8 neighbours; neighbours outside the image count as
  not traversable.
- D is OpenCV's 3x3 chamfer distance (``cv2.distanceTransform``, ``DIST_L2``, mask 3): steps of
  0.955 along rows/columns and 1.3693 diagonally, the quasi-Euclidean grassfire metric of the paper.
  A pixel of the class itself has D = 0; an absent class adds no term.
- Obstacle classes each get their own transform: sum_j c_bj / D_ij^2 is not a function of the
  distance to their union. Interest classes share one transform: D_l is the distance to the nearest
  pixel of any of them.
- Depth is valid in [z_min, z_max]; 0, NaN, inf or out of range gives U = 0 for every role.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from services.sampler.config import ClassRole, SamplerConfig

LABEL_IDS = 256
MIN_EXP_ARG = -87.0


@dataclass(frozen=True)
class RoleTable:
    """The role configuration resolved against one label image's class name table (per id)."""

    traversable: np.ndarray  # (256,) uint8, 1 for traversable ids
    c_a: np.ndarray  # (256,) float32, c_a of traversable ids
    base: np.ndarray  # (256,) float32, fixed utility of non-traversable ids (baseline, interest)
    interest: np.ndarray  # (256,) uint8, 1 for object-of-interest ids
    obstacles: tuple[tuple[tuple[int, ...], float], ...]  # (ids of one obstacle class, its c_b)
    unknown: tuple[str, ...]  # names in the table with no configured role
    n_classes: int

    @property
    def single_c_a(self) -> float | None:
        values = np.unique(self.c_a[self.traversable.astype(bool)])
        return float(values[0]) if len(values) == 1 else None


def role_table(classes: list[str] | tuple[str, ...], config: SamplerConfig) -> RoleTable:
    """Ids beyond the name table, and names without a role, get ``config.unknown_class_role``."""
    traversable = np.zeros(LABEL_IDS, np.uint8)
    c_a = np.zeros(LABEL_IDS, np.float32)
    base = np.zeros(LABEL_IDS, np.float32)
    interest = np.zeros(LABEL_IDS, np.uint8)
    obstacle_ids: dict[str, list[int]] = {}
    obstacle_c_b: dict[str, float] = {}
    unknown = []
    for i in range(LABEL_IDS):
        name = classes[i] if i < len(classes) else f"<id {i}>"
        role = config.roles.get(name) if i < len(classes) else None
        if role is None:
            role = config.unknown_class_role
            if i < len(classes):
                unknown.append(name)
        _resolve(role, config, i, traversable, c_a, base)
        interest[i] = role.is_interest
        if role.role == "obstacle":
            obstacle_ids.setdefault(name if i < len(classes) else "<unknown>", []).append(i)
            obstacle_c_b[name if i < len(classes) else "<unknown>"] = config.c_b if role.c_b is None else role.c_b
    obstacles = tuple((tuple(ids), obstacle_c_b[name]) for name, ids in obstacle_ids.items())
    return RoleTable(traversable, c_a, base, interest, obstacles, tuple(unknown), len(classes))


def _resolve(role: ClassRole, config: SamplerConfig, i: int, traversable, c_a, base) -> None:
    if role.role == "traversable":
        traversable[i] = 1
        c_a[i] = config.c_a if role.c_a is None else role.c_a
    elif role.role == "baseline":
        base[i] = config.baseline_value if role.value is None else role.value
    elif role.role == "interest":
        base[i] = 0.0 if role.value is None else role.value


def valid_depth(depth: np.ndarray, z_min: float, z_max: float) -> np.ndarray:
    """uint8 mask, 255 where z_min <= depth <= z_max (NaN and inf fall outside)."""
    return cv2.inRange(depth, float(z_min), float(z_max))


def class_mask(labels: np.ndarray, ids: tuple[int, ...]) -> np.ndarray:
    """uint8 image that is 0 on the class and nonzero elsewhere: the input a distance transform wants."""
    if len(ids) == 1:
        return (labels != ids[0]).view(np.uint8)
    lut = np.full(LABEL_IDS, 1, np.uint8)
    lut[list(ids)] = 0
    return cv2.LUT(labels, lut)


def distance_to(mask: np.ndarray) -> np.ndarray:
    return cv2.distanceTransform(mask, cv2.DIST_L2, cv2.DIST_MASK_3)


def neighbour_count(traversable: np.ndarray) -> np.ndarray:
    """k_i: traversable 8-neighbours (the box sum over 3x3 minus the pixel; zero padding outside)."""
    box = cv2.boxFilter(traversable, cv2.CV_32F, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
    return cv2.subtract(box, traversable, dtype=cv2.CV_32F)


def present_ids(labels: np.ndarray) -> np.ndarray:
    """(256,) bool: which label ids occur in the image."""
    return cv2.calcHist([labels], [0], None, [LABEL_IDS], [0, LABEL_IDS]).ravel() > 0


def utility(
    labels: np.ndarray,
    depth: np.ndarray,
    table: RoleTable,
    config: SamplerConfig,
    z_range: tuple[float, float],
    present: np.ndarray | None = None,
) -> np.ndarray:
    """U(i) for every pixel, float32, shape of ``labels``; ``present`` from ``present_ids`` if known."""
    present = present_ids(labels) if present is None else present
    traversable = cv2.LUT(labels, table.traversable)
    valid = valid_depth(depth, *z_range)

    # c_a k_i, with one c_a per traversable class when they differ.
    u = neighbour_count(traversable)
    single = table.single_c_a
    u *= cv2.LUT(labels, table.c_a) if single is None else np.float32(single)

    # - sum_j c_bj / D_ij^2, one transform per obstacle class present.
    for ids, c_b in table.obstacles:
        if present[list(ids)].any():
            d = distance_to(class_mask(labels, ids))
            d *= d
            with np.errstate(divide="ignore", invalid="ignore"):  # D = 0 only on the class itself: masked below
                u -= np.divide(np.float32(c_b), d, out=d)

    # + e^(1 - c_c D_l), nothing when no object of interest is in view.
    interest_ids = tuple(np.flatnonzero(table.interest & present).tolist())
    if interest_ids:
        arg = distance_to(class_mask(labels, interest_ids))
        arg *= np.float32(-config.c_c)
        arg += np.float32(1.0)
        # Below -87 e^x is under float32's smallest normal: 0 to float precision, and denormals are slow.
        u += cv2.exp(np.maximum(arg, np.float32(MIN_EXP_ARG), out=arg))

    # + c_d z_i, then the rectification, on traversable pixels with valid depth only.
    u = cv2.scaleAdd(cv2.copyTo(depth, valid), config.c_d, u)
    np.maximum(u, np.float32(0.0), out=u)
    u = cv2.copyTo(u, cv2.bitwise_and(valid, traversable))

    # Non-traversable classes with a fixed utility (baseline, interest), where depth is valid.
    if (present & (table.base > 0)).any():
        u += cv2.copyTo(cv2.LUT(labels, table.base), valid)
    return u


def uniform(labels: np.ndarray, depth: np.ndarray, table: RoleTable, z_range: tuple[float, float]) -> np.ndarray:
    """The benchmark baseline: 1 on every traversable pixel with valid depth."""
    traversable = cv2.LUT(labels, table.traversable)
    return cv2.copyTo(traversable, valid_depth(depth, *z_range)).astype(np.float32)
