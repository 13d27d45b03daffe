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

from services.sampler.config import SamplerConfig

LABEL_IDS = 256
MIN_EXP_ARG = -87.0
Box = tuple[int, int, int, int]  # x, y, width, height


@dataclass(frozen=True)
class RoleTable:
    """The role configuration resolved against one label image's class name table (per id)."""

    traversable: np.ndarray  # (256,) uint8, 1 for traversable ids
    c_a: np.ndarray  # (256,) float32, c_a of traversable ids
    base: np.ndarray  # (256,) float32, fixed utility of non-traversable ids (baseline, interest)
    interest_ids: tuple[int, ...]  # every object-of-interest id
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
    return RoleTable(traversable, c_a, base, tuple(interest), obstacles, tuple(dict.fromkeys(unknown)), len(classes))


def valid_depth(depth: np.ndarray, z_min: float, z_max: float) -> np.ndarray:
    """uint8 mask, 255 where z_min <= depth <= z_max (NaN and inf fall outside)."""
    return cv2.inRange(depth, float(z_min), float(z_max))


def class_pixels(labels: np.ndarray, ids: tuple[int, ...]) -> np.ndarray:
    """uint8 image, 1 on the class (any of ``ids``) and 0 elsewhere."""
    if len(ids) == 1:
        return (labels == ids[0]).view(np.uint8)
    lut = np.zeros(LABEL_IDS, np.uint8)
    lut[list(ids)] = 1
    return cv2.LUT(labels, lut)


def distance_to(not_class: np.ndarray) -> np.ndarray:
    """Chamfer distance of every pixel to the nearest zero pixel of ``not_class``."""
    return cv2.distanceTransform(not_class, cv2.DIST_L2, cv2.DIST_MASK_3)


def union(a: Box, b: Box) -> Box:
    x, y = min(a[0], b[0]), min(a[1], b[1])
    return x, y, max(a[0] + a[2], b[0] + b[2]) - x, max(a[1] + a[3], b[1] + b[3]) - y


def distance_in(labels: np.ndarray, ids: tuple[int, ...], box: Box) -> np.ndarray | None:
    """D from each pixel of ``box`` to the class; None when the class is not in view.

    The transform runs on the bounding box of ``box`` and the class only. That is exact: a shortest
    chamfer path between two pixels stays in their bounding box, so every pixel of ``box`` and every
    pixel of the class are in the crop, and so is the path between them.
    """
    target = class_pixels(labels, ids)
    found = cv2.boundingRect(target)
    if found[2] == 0:
        return None
    x, y, w, h = union(box, found)
    d = distance_to((target[y : y + h, x : x + w] == 0).view(np.uint8))
    return d[box[1] - y : box[1] - y + box[3], box[0] - x : box[0] - x + box[2]]


def neighbour_count(traversable: np.ndarray, box: Box) -> np.ndarray:
    """k_i over ``box``: the 3x3 box sum minus the pixel, on the box grown by one pixel where the
    image allows (zero padding only outside the image, i.e. outside counts as not traversable)."""
    x0, y0 = max(box[0] - 1, 0), max(box[1] - 1, 0)
    x1 = min(box[0] + box[2] + 1, traversable.shape[1])
    y1 = min(box[1] + box[3] + 1, traversable.shape[0])
    t = traversable[y0:y1, x0:x1]
    k = cv2.boxFilter(t, cv2.CV_32F, (3, 3), normalize=False, borderType=cv2.BORDER_CONSTANT)
    k = cv2.subtract(k, t, dtype=cv2.CV_32F)
    return k[box[1] - y0 : box[1] - y0 + box[3], box[0] - x0 : box[0] - x0 + box[2]]


def utility(
    labels: np.ndarray,
    depth: np.ndarray,
    table: RoleTable,
    config: SamplerConfig,
    z_range: tuple[float, float],
) -> np.ndarray:
    """U(i) for every pixel, float32, shape of ``labels``.

    Eq. (1) is evaluated on the bounding box of the traversable pixels with valid depth (the only
    pixels it applies to); everything else holds its class's fixed utility or 0.
    """
    traversable = cv2.LUT(labels, table.traversable)
    valid = valid_depth(depth, *z_range)
    drive = cv2.bitwise_and(valid, traversable)
    out = cv2.copyTo(cv2.LUT(labels, table.base), valid)  # baseline / interest values where depth is valid
    box = cv2.boundingRect(drive)
    if box[2] == 0:
        return out
    region = (slice(box[1], box[1] + box[3]), slice(box[0], box[0] + box[2]))

    # c_a k_i, with one c_a per traversable class when they differ.
    u = neighbour_count(traversable, box)
    single = table.single_c_a
    u *= cv2.LUT(labels[region], table.c_a) if single is None else np.float32(single)

    # - sum_j c_bj / D_ij^2, one transform per obstacle class in view.
    for ids, c_b in table.obstacles:
        d = distance_in(labels, ids, box) if c_b != 0 else None
        if d is not None:
            d = cv2.multiply(d, d)
            with np.errstate(divide="ignore"):  # D = 0 only on the class itself, never a drive pixel
                u -= np.divide(np.float32(c_b), d, out=d)

    # + e^(1 - c_c D_l), nothing when no object of interest is in view.
    d = distance_in(labels, table.interest_ids, box) if table.interest_ids else None
    if d is not None:
        arg = cv2.scaleAdd(d, -config.c_c, np.ones_like(d))
        # Below -87 e^x is under float32's smallest normal: 0 to float precision, and denormals are slow.
        u += cv2.exp(np.maximum(arg, np.float32(MIN_EXP_ARG), out=arg))

    # + c_d z_i and the rectification; NaN or inf where depth is invalid, which the mask drops.
    u = cv2.scaleAdd(depth[region], config.c_d, u)
    np.maximum(u, np.float32(0.0), out=u)
    np.copyto(out[region], u, where=drive[region].view(bool))
    return out


def uniform(labels: np.ndarray, depth: np.ndarray, table: RoleTable, z_range: tuple[float, float]) -> np.ndarray:
    """The benchmark baseline: 1 on every traversable pixel with valid depth."""
    traversable = cv2.LUT(labels, table.traversable)
    return cv2.copyTo(traversable, valid_depth(depth, *z_range)).astype(np.float32)
