"""One frame's waypoint selection: utility U (eq. 1), distribution P (eq. 2), m sampled pixels.

numpy/OpenCV (numba for the draws) on arrays and schema objects; no bus. Projection lives in
``projection.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numba import njit

from schemas import CameraInfo
from schemas.classes import CLASS_ID, CLASSES
from services.sampler.approach import approach_crosses
from services.sampler.config import SamplerConfig
from services.sampler.hazards import hazard_pixels
from services.sampler.utility import RoleTable, role_table, uniform, utility, valid_depth

MAX_DRAWS_PER_SAMPLE = 64  # rejection draws per wanted pixel before the exact fallback


class SamplerError(Exception):
    """A frame that cannot be sampled at all (the node drops it and counts ``dropped.<reason>``)."""

    reason = "bad_frame"


class FrameMismatch(SamplerError):
    reason = "size_mismatch"


class UtilityNotFinite(SamplerError):
    reason = "utility_not_finite"


@dataclass(frozen=True)
class Selection:
    """The sampled pixels of one frame, and the maps they were drawn from."""

    pixels: np.ndarray  # (k, 2) int32, (u, v), in draw order: k <= m * per_goal
    utility: np.ndarray  # (k,) float32, U at the pixels
    depth: np.ndarray  # (k,) float32, z at the pixels (m)
    U: np.ndarray  # (H, W) float32
    total: float  # sum of U
    reason: str  # why nothing was sampled ("" when something was)
    unknown_present: tuple[str, ...]  # class names in view that had no role
    ids_beyond_table: bool  # label ids >= len(classes) in view
    crossing_hazard: int  # sampled pixels refused: their approach crosses a hazard class
    hazard_pixels: np.ndarray  # (K, 2) int32 (u, v) of hazard pixels, hazards.py
    hazard_depth: np.ndarray  # (K,) float32, their depth
    doubtful: int = 0  # traversable or interest pixels ignored for their labels' low confidence

    @property
    def has_hazards(self) -> bool:
        return len(self.hazard_pixels) > 0

    @property
    def empty(self) -> bool:
        return len(self.pixels) == 0

    @property
    def P(self) -> np.ndarray:
        return probability(self.U, self.total)


def probability(U: np.ndarray, total: float | None = None) -> np.ndarray:
    """Eq. (2): P = U / sum U (float64; all zeros when the sum is zero)."""
    total = float(U.sum(dtype=np.float64)) if total is None else total
    return U / total if total > 0 else np.zeros(U.shape)


def row_sums(U: np.ndarray) -> np.ndarray:
    """Sum of U over each row, float64: the first level of the sampler, and sum U with one more add."""
    return cv2.reduce(U, 1, cv2.REDUCE_SUM, dtype=cv2.CV_64F).ravel()


def sample_indices(U: np.ndarray, m: int, rng: np.random.Generator, replace: bool, rows=None) -> np.ndarray:
    """m flat indices drawn from P = U / sum U, in O(n + m (log H + W)).

    Two levels of cumulative sum + binary search, which is exactly P: a row with probability
    rows[r] / sum U, then a column with probability U[r, c] / rows[r]. Only the row sums touch every
    pixel (one vectorised pass); the flat cumulative sum over all n pixels that a one-level search
    needs is a sequential pass that cost more than the rest of the sampling here.

    Without replacement it is successive sampling: each pixel is the first draw of an i.i.d. stream
    from P that is not already chosen, i.e. a draw from P renormalised over the pixels not yet taken.
    Fewer than m come back only when fewer than m pixels have U > 0.
    """
    rows = row_sums(U) if rows is None else rows
    row_cdf = np.cumsum(rows)
    total = row_cdf[-1] if len(row_cdf) else 0.0
    if not total > 0:
        return np.zeros(0, np.int64)
    draw = lambda k: _draw(U, rows, row_cdf, rng.random(k) * total)  # noqa: E731
    if replace:
        return draw(m)
    chosen: dict[int, None] = {}
    for _ in range(MAX_DRAWS_PER_SAMPLE):
        for i in draw(m - len(chosen)).tolist():
            chosen.setdefault(i, None)
            if len(chosen) == m:
                return np.fromiter(chosen, np.int64)
    return _sample_exactly(U.ravel(), list(chosen), m, rng)


@njit(cache=True, nogil=True, error_model="numpy")
def _draw(U, rows, row_cdf, targets):
    # side="right" never lands on a zero-weight row or pixel (a flat step of a cdf); the clips only
    # keep round-off at the very top of a cdf from stepping past the last positive row or pixel.
    # Compiled: with a few draws, numpy's calls cost more than the arithmetic.
    last_row = len(rows) - 1
    while rows[last_row] <= 0:
        last_row -= 1
    flat = np.empty(len(targets), np.int64)
    for n in range(len(targets)):
        r = min(np.searchsorted(row_cdf, targets[n], side="right"), last_row)
        row, total = U[r], 0.0
        for x in row:
            total += x  # the row's cdf at its end, summed in the same order
        top = np.nextafter(total, 0.0)
        offset = min(max(targets[n] - (row_cdf[r] - rows[r]), 0.0), top)
        column, cdf = 0, np.float64(row[0])
        while cdf <= offset:  # searchsorted(side="right") on the row's cumulative sum
            column += 1
            cdf += row[column]
        flat[n] = r * U.shape[1] + column
    return flat


def _sample_exactly(flat: np.ndarray, chosen: list[int], m: int, rng: np.random.Generator) -> np.ndarray:
    """Fallback when the pixels already taken hold almost all the mass: remove them and redraw."""
    weights = flat.astype(np.float64)
    weights[chosen] = 0.0
    while len(chosen) < m:
        cdf = np.cumsum(weights)
        if not cdf[-1] > 0:
            break
        i = int(np.searchsorted(cdf, rng.random() * cdf[-1], side="right"))
        chosen.append(i)
        weights[i] = 0.0
    return np.asarray(chosen, np.int64)


def depth_range(config: SamplerConfig, camera: CameraInfo) -> tuple[float, float]:
    z_min = camera.depth_min if config.min_depth is None else config.min_depth
    z_max = camera.depth_max if config.max_depth is None else config.max_depth
    return z_min, z_max


class Sampler:
    """Holds the configuration, the seeded RNG and the role tables resolved per class-name table."""

    def __init__(self, config: SamplerConfig):
        self.config = config
        self.rng = np.random.default_rng(config.seed)
        self._tables: dict[tuple[str, ...], RoleTable] = {}

    def reconfigure(self, config: SamplerConfig) -> None:
        if config.seed != self.config.seed:
            self.rng = np.random.default_rng(config.seed)
        self.config = config
        self._tables.clear()

    def table(self, classes: list[str] | tuple[str, ...]) -> RoleTable:
        key = tuple(classes)
        if key not in self._tables:
            self._tables[key] = role_table(key, self.config)
        return self._tables[key]

    def utility_map(self, labels: np.ndarray, depth: np.ndarray, classes, camera: CameraInfo) -> np.ndarray:
        check_frame(labels, depth, camera)
        return self._utility(labels, depth, self.table(classes), depth_range(self.config, camera))

    def _utility(self, labels: np.ndarray, depth: np.ndarray, table: RoleTable, z_range) -> np.ndarray:
        if self.config.mode == "uniform":
            return uniform(labels, depth, table, z_range)
        return utility(labels, depth, table, self.config, z_range)

    def select(self, labels: np.ndarray, depth: np.ndarray, classes, camera: CameraInfo,
               confidence: np.ndarray | None = None, per_goal: int = 1) -> Selection:
        """m * ``per_goal`` draws (the node keeps m of them, those off explored ground)."""
        check_frame(labels, depth, camera, confidence)
        table, z_range = self.table(classes), depth_range(self.config, camera)
        certain, doubtful = without_doubtful(labels, confidence, table, self.config.min_confidence)
        U = self._utility(certain, depth, table, z_range)
        rows = row_sums(U)
        if not np.isfinite(rows).all():
            raise UtilityNotFinite("the utility is not finite (infinite depths inside the camera's depth range?)")
        flat = sample_indices(U, self.config.m * per_goal, self.rng, self.config.replace, rows)
        v, u = np.divmod(flat, labels.shape[1])
        crossing = approach_crosses(labels, np.column_stack([u, v]), depth.ravel()[flat], camera, table.hazard,
                                    self.config.approach_half_width)
        flat, u, v = flat[~crossing], u[~crossing], v[~crossing]
        hazards, hazard_depth = hazard_pixels(labels, depth, table.hazard, z_range, self.config.hazard_stride)
        reason = "" if len(flat) else empty_reason(certain, depth, table, z_range, self.config.mode == "uniform")
        return Selection(
            pixels=np.column_stack([u, v]).astype(np.int32),
            utility=U.ravel()[flat].astype(np.float32),
            depth=depth.ravel()[flat].astype(np.float32),
            U=U,
            total=float(rows.sum()),
            reason=reason,
            unknown_present=unknown_in_view(labels, classes, table),
            ids_beyond_table=len(classes) < 256 and int(labels.max()) >= len(classes),
            crossing_hazard=int(crossing.sum()),
            hazard_pixels=hazards,
            hazard_depth=hazard_depth,
            doubtful=doubtful,
        )


def first_outside(inside: np.ndarray, m: int) -> np.ndarray:
    """Which draws to keep: the first m (in draw order) of those not ``inside`` the explored region."""
    outside = ~np.asarray(inside, bool)
    return outside & (np.cumsum(outside) <= m)


def without_doubtful(labels: np.ndarray, confidence: np.ndarray | None, table: RoleTable,
                     threshold: float) -> tuple[np.ndarray, int]:
    """The labels with each traversable or object-of-interest pixel of confidence below ``threshold`` (or
    NaN) given an ignored id, and how many there were."""
    if confidence is None or threshold <= 0 or table.ignored_id is None:
        return labels, 0
    doubtful = (cv2.LUT(labels, table.draws_goals) > 0) & ~(confidence >= threshold)
    count = int(np.count_nonzero(doubtful))
    if count == 0:
        return labels, 0
    certain = labels.copy()
    certain[doubtful] = table.ignored_id
    return certain, count


def unknown_in_view(labels: np.ndarray, classes, table: RoleTable) -> tuple[str, ...]:
    """The class names without a role that label some pixel."""
    return tuple(name for name in table.unknown
                 if np.isin(labels, [i for i, n in enumerate(classes) if n == name]).any())


def check_frame(labels: np.ndarray, depth: np.ndarray, camera: CameraInfo, confidence: np.ndarray | None = None) -> None:
    if labels.ndim != 2 or labels.size == 0:
        raise FrameMismatch(f"label image has shape {labels.shape}")
    if labels.shape != depth.shape:
        raise FrameMismatch(f"labels {labels.shape} and depth {depth.shape} differ in size")
    if confidence is not None and confidence.shape != labels.shape:
        raise FrameMismatch(f"labels {labels.shape} and their confidence {confidence.shape} differ in size")
    if (camera.height, camera.width) != labels.shape:
        raise FrameMismatch(f"camera info is {camera.width}x{camera.height}, labels {labels.shape[1]}x{labels.shape[0]}")


def empty_reason(labels: np.ndarray, depth: np.ndarray, table: RoleTable, z_range: tuple[float, float],
                 uniform: bool = False) -> str:
    valid = valid_depth(depth, *z_range) > 0
    if not valid.any():
        return f"no pixel has valid depth in [{z_range[0]:g}, {z_range[1]:g}] m"
    usable = cv2.LUT(labels, table.traversable) > 0
    if not uniform:
        usable |= cv2.LUT(labels, table.base) > 0
    what = "traversable" if uniform else "traversable or baseline"
    if not usable.any():
        return f"no {what} pixel (all obstacle, ignored or unknown classes)"
    if not (usable & valid).any():
        return f"no {what} pixel has valid depth in [{z_range[0]:g}, {z_range[1]:g}] m"
    return "utility is zero everywhere after rectification"


def warm_up(config: SamplerConfig) -> None:
    """Compile (or load from numba's cache) every kernel a frame uses, before the first real frame needs it."""
    labels = np.full((24, 32), CLASS_ID["ground"], np.uint8)
    labels[:6], labels[8:10, 10:14], labels[6:8, 20:22] = CLASS_ID["wall"], CLASS_ID["rock"], CLASS_ID["sign"]
    labels[14:16, 2:6] = CLASS_ID["mud"]
    depth = np.repeat(np.linspace(12.0, 1.0, 24, dtype=np.float32)[:, None], 32, axis=1)
    camera = CameraInfo(width=32, height=24, fx=16.0, fy=16.0, cx=16.0, cy=12.0)
    for mode in ("utility", "uniform"):
        Sampler(config.model_copy(update={"mode": mode})).select(labels, depth, CLASSES, camera)
