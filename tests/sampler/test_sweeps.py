"""The kernels' building blocks against plain loops: the interleaved row scans, the four-sweep chamfer
transform (exact, in fixed point, against OpenCV's two-pass order), the sweeps restricted to the drive
rows and columns, the first rows of labels, and the compiled draws."""

import numpy as np
import pytest

from services.sampler import kernels
from services.sampler.core import _draw
from services.sampler.utility import STEPS, fixed_point

INF = int(kernels.INF)


def plain_scan(row: np.ndarray, axial: int) -> np.ndarray:
    out, t = row.copy(), INF
    for j in range(len(out)):
        t = out[j] = min(int(out[j]), t + axial)
    return out


def two_pass(seeds: np.ndarray, axial: int, diagonal: int) -> np.ndarray:
    """OpenCV's raster order: forward mask from above and the left, backward from below and the right."""
    h, w = seeds.shape
    d = np.full((h + 2, w + 2), INF, np.int64)
    d[1:-1, 1:-1] = np.where(seeds, 0, INF)
    steps = [(-1, -1, diagonal), (-1, 0, axial), (-1, 1, diagonal), (0, -1, axial)]
    for sweep in (1, -1):
        for i in range(h)[::sweep]:
            for j in range(w)[::sweep]:
                y, x = i + 1, j + 1
                d[y, x] = min([d[y, x]] + [d[y + sweep * dy, x + sweep * dx] + c for dy, dx, c in steps])
    return d[1:-1, 1:-1]


@pytest.mark.parametrize("length", [1, 2, 7, 64, 641])
def test_interleaved_scans_equal_one_scan_per_row_also_for_repeated_rows(length):
    rng = np.random.default_rng(length)
    axial = int(fixed_point(480, 640, "opencv_l2")[1])
    rows = rng.integers(0, 50 * axial, (3, length)).astype(np.int32)
    rows[1, rng.random(length) < 0.8] = INF  # mostly far
    rows[2] = INF  # nothing in reach: stays INF, never overflows
    expected = [plain_scan(r, axial) for r in rows]
    a, b, c = rows.copy()
    kernels._scan(a, b, c, b, axial)  # b twice: as the last block of an image of fewer rows
    for got, want in zip((a, b, c), expected, strict=True):
        np.testing.assert_array_equal(got, want)
    assert (c == INF).all()
    back = rows[0].copy()
    kernels._scan(back[::-1], back[::-1], back[::-1], back[::-1], axial)
    np.testing.assert_array_equal(back, plain_scan(rows[0][::-1], axial)[::-1])


@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (5, 6), (23, 17)])
@pytest.mark.parametrize("density", [0.0, 0.02, 0.3])
@pytest.mark.parametrize("metric", STEPS)
def test_four_sweeps_give_the_two_pass_transform_exactly(shape, density, metric):
    rng = np.random.default_rng(int(density * 100) + shape[0])
    labels = (rng.random(shape) < density).astype(np.uint8)
    labels[rng.integers(0, shape[0]), rng.integers(0, shape[1])] |= density > 0
    _, axial, diagonal = fixed_point(*shape, metric)
    d = np.empty((shape[0] + 2, shape[1] + 2), np.int32)
    kernels.chamfer(d, labels, np.ones(1, np.uint8), axial, diagonal)
    expected = two_pass(labels > 0, int(axial), int(diagonal))
    if density == 0:
        assert (d[1:-1, 1:-1] >= INF).all() and (expected >= INF).all()
    else:
        np.testing.assert_array_equal(d[1:-1, 1:-1], expected)


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("metric", STEPS)
def test_sweeps_on_the_drive_rows_only_give_the_full_transform_there(seed, metric):
    # Random drive spans (some rows without), the first drive row below the class's first row or
    # above it, two labels of one class: the penalty there is the one of the full transform.
    rng = np.random.default_rng(seed)
    h, w = (int(n) for n in rng.integers(6, 40, 2))
    labels = rng.choice([0, 0, 0, 0, 3, 7], (h, w)).astype(np.uint8)
    labels[: int(rng.integers(0, h))] = 0  # the class starts some way down, but for one pixel
    labels[rng.integers(0, 3), rng.integers(0, w)] = 7 if seed % 2 else 0
    drive_top = int(rng.integers(0, h))
    spans = np.sort(rng.integers(0, w, (h, 2)), axis=1)
    spans[rng.random(h) < 0.3] = (w, -1)
    spans[:drive_top] = (w, -1)
    shift, axial, diagonal = fixed_point(h, w, metric)
    ids = np.array([3, 7], np.uint8)
    first = np.full(256, -1, np.int64)
    kernels.first_rows(labels, ids, first)
    top = min(drive_top, int(first[ids][first[ids] >= 0].min()))
    d = np.empty((h + 2, w + 2), np.int32)
    acc = np.zeros((h, w), np.float32)
    scale, c_b = np.float32(2.0**-shift), np.float32(5.0)
    kernels.distance_terms(d, labels, ids, top, drive_top, spans, c_b, (np.ones(1), np.ones(1), np.ones(1)), axial,
                           diagonal, scale, acc)
    full = two_pass(np.isin(labels, ids), int(axial), int(diagonal)).astype(np.float32) * scale
    expected = np.zeros((h, w), np.float32)
    with np.errstate(divide="ignore"):  # -inf on the class's own pixels, in both
        for i, (a, b) in enumerate(spans):
            expected[i, a : b + 1] -= c_b / (full[i, a : b + 1] * full[i, a : b + 1])
    np.testing.assert_array_equal(acc, expected)


def test_first_rows_of_labels_present_absent_or_none_asked():
    labels = np.zeros((30, 20), np.uint8)
    labels[4, 19], labels[17, 0], labels[29, 5] = 3, 8, 3
    first = np.full(256, -1, np.int64)
    kernels.first_rows(labels, np.array([8, 3, 200], np.uint8), first)
    assert (first[8], first[3], first[200]) == (17, 4, -1) and (first[[0, 1]] == -1).all()
    kernels.first_rows(labels, np.zeros(0, np.uint8), first)  # no class with a term


def numpy_draw(U, rows, row_cdf, targets):
    """The two-level search with numpy (the compiled loop replaced it)."""
    last_row = int(np.flatnonzero(rows > 0)[-1])
    r = np.minimum(np.searchsorted(row_cdf, targets, side="right"), last_row)
    cdf = np.cumsum(U[r], axis=1, dtype=np.float64)
    offset = np.clip(targets - (row_cdf[r] - rows[r]), 0.0, np.nextafter(cdf[:, -1], 0.0))
    return r * U.shape[1] + (cdf <= offset[:, None]).sum(axis=1)


@pytest.mark.parametrize("seed", range(4))
def test_compiled_draws_equal_the_numpy_search(seed):
    rng = np.random.default_rng(seed)
    U = rng.random((9, 13)).astype(np.float32) * (rng.random((9, 13)) < 0.4)
    U[[0, 4, 8]] = 0  # zero rows first, inside and last
    U[2, :] = [0] * 12 + [1e-30]  # all of a row's mass at its end
    rows = U.sum(axis=1, dtype=np.float64)
    row_cdf = np.cumsum(rows)
    targets = np.concatenate([rng.random(500) * row_cdf[-1], [0.0, row_cdf[-1], np.nextafter(row_cdf[-1], 0)]])
    got = _draw(U, rows, row_cdf, targets)
    np.testing.assert_array_equal(got, numpy_draw(U, rows, row_cdf, targets))
    assert (U.ravel()[got] > 0).all()
