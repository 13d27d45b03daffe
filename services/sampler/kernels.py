"""Eq. (1)'s per-pixel loops, compiled with numba (``cache=True``: compiled once per machine).

The row loops get their rows as separate arrays, so that LLVM can vectorise them (it cannot see two
rows of one array as disjoint). Table lookups do not vectorise (no gathers): each pixel gets one.

The 3x3 chamfer transform runs in integer fixed point, as OpenCV's does, on ``dist`` (H + 2, W + 2)
int32 with a border of INF, in four sweeps instead of OpenCV's two. On the full grid, with steps
axial <= diagonal <= 2 axial (both metrics of utility.STEPS), a shortest path from a seed can always
be ordered as steps that each go one row down (or each one row up), then steps along a row: a sweep
down the image and one up it (each row from its neighbours in the row before: independent pixels,
vectorised) relax the first part, two scans along a row the second. Only the drive rows need the
scans, the serial part: d[x] = min(d[x], d[x -+ 1] + axial), and the rows' scans are independent, so
four run interleaved. The scans of a row may run before the sweep up reads it: their values are path
lengths too, no shorter than the distance. The result is the two-pass one exactly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

INF = np.int32(1 << 30)  # above every distance (see utility.fixed_point); INF + a path fits in int32
LO_BITS = 10  # the exp tables split a distance into whole pixels and two fields of fraction bits


@njit(nogil=True, error_model="numpy")
def _lookup(labels, table, out):
    for j in range(out.shape[0]):
        out[j] = table[labels[j]]


@njit(nogil=True, error_model="numpy")
def _split(out, depth, z_min, z_max, trav):
    width = np.int32(out.shape[0])
    first, last = width, np.int32(-1)  # int32: twice the lanes of the int64 loop index
    for j in range(width):
        z = depth[j]
        valid = (z >= z_min) & (z <= z_max)  # False for NaN
        t = out[j] < 0
        trav[j] = t
        out[j] = max(out[j], np.float32(0.0)) if valid else np.float32(0.0)
        drive = valid & t
        first = min(first, np.int32(j) if drive else width)
        last = max(last, np.int32(j) if drive else np.int32(-1))
    return first, last


@njit(nogil=True, error_model="numpy")
def _neighbours(acc, above, here, below, c_a):
    for j in range(acc.shape[0]):
        k = above[j] + above[j + 1] + above[j + 2] + here[j] + here[j + 2] + below[j] + below[j + 1] + below[j + 2]
        acc[j] = c_a * np.float32(k)


@njit(nogil=True, error_model="numpy")
def _per_class(acc, labels, c_a):
    for j in range(acc.shape[0]):
        acc[j] *= c_a[labels[j]]


@njit(cache=True, nogil=True, error_model="numpy")
def fixed_terms(labels, depth, z_min, z_max, code, c_a, per_class, out, trav, drive_cols, acc):
    """U where eq. (1) does not apply, the traversable mask into ``trav`` (inside its zero border),
    each row's first and last drive column, and c_a k_i into ``acc`` on the drive pixels, a row behind
    (k_i needs the mask of the row below). ``code`` per label: the fixed utility, or -1 for a
    traversable class (its fixed utility is 0), so that one lookup gives both. ``c_a``: the one value
    (the loop vectorises) or, with ``per_class``, the table per label."""
    height, width = labels.shape
    for i in range(height + 1):
        if i < height:
            _lookup(labels[i], code, out[i])
            drive_cols[i, 0], drive_cols[i, 1] = _split(out[i], depth[i], z_min, z_max, trav[i + 1, 1 : width + 1])
        r = max(i - 1, 0)
        first, last = drive_cols[r, 0], drive_cols[r, 1] + 1
        if i > 0 and first < last:
            one = np.float32(1.0) if per_class else c_a[0]
            _neighbours(acc[r, first:last], trav[r, first:], trav[r + 1, first:], trav[r + 2, first:], one)
            if per_class:
                _per_class(acc[r, first:last], labels[r, first:last], c_a)


@njit(nogil=True, error_model="numpy")
def _holds(row, k):
    hit = False
    for j in range(row.shape[0]):
        hit |= row[j] == k
    return hit


@njit(cache=True, nogil=True, error_model="numpy")
def first_rows(labels, ids, first_row):
    """Into ``first_row`` (-1 where absent) the first row of each label of ``ids``, in one pass (a
    label not in view costs a pass over the image: cheaper than a lookup per pixel)."""
    missing = len(ids)
    for i in range(labels.shape[0]):
        for k in ids:
            if first_row[k] < 0 and _holds(labels[i], k):
                first_row[k] = i
                missing -= 1
        if missing == 0:
            return


@njit(nogil=True, error_model="numpy")
def _from_above(cur, left, mid, right, labels, k, axial, diagonal):
    for j in range(cur.shape[0]):
        v = min(np.int32(left[j] + diagonal), np.int32(mid[j] + axial), np.int32(right[j] + diagonal))
        cur[j] = np.int32(0) if labels[j] == k else v


@njit(nogil=True, error_model="numpy")
def _seed(cur, labels, k):
    for j in range(cur.shape[0]):
        cur[j] = np.int32(0) if labels[j] == k else cur[j]


@njit(nogil=True, error_model="numpy")
def _from_below(cur, left, mid, right, axial, diagonal):
    for j in range(cur.shape[0]):
        cur[j] = min(cur[j], np.int32(left[j] + diagonal), np.int32(mid[j] + axial), np.int32(right[j] + diagonal))


@njit(nogil=True, error_model="numpy")
def _scan(a, b, c, e, axial):
    """d[x] = min(d[x], d[x - 1] + axial) along four rows at once: four independent serial chains
    keep the core busy where one waits on its own latency. A row may come more than once (the scan
    is idempotent)."""
    s = t = u = v = INF
    for j in range(a.shape[0]):
        s = min(a[j], np.int32(s + axial))
        a[j] = s
        t = min(b[j], np.int32(t + axial))
        b[j] = t
        u = min(c[j], np.int32(u + axial))
        c[j] = u
        v = min(e[j], np.int32(v + axial))
        e[j] = v


@njit(nogil=True, error_model="numpy")
def _slot(i, keep):
    """The row of ``d`` that holds image row i: only the sweep down reads the rows above keep - 1,
    so they take turns in two rows (less memory traffic)."""
    return i + 1 if i >= keep - 2 else keep - (keep - 1 - i) % 2


@njit(nogil=True, error_model="numpy")
def _down(d, labels, ids, top, keep, axial, diagonal):
    """The sweep down rows top.. from the seeds (labels of ``ids``; a shortest path stays in the rows
    between its ends, so none starts above ``top``), kept from row keep - 1 on, and the borders for
    the sweep up."""
    height, width = labels.shape
    d[_slot(top - 1, keep)] = INF
    d[height + 1] = INF
    d[:, 0] = INF
    d[:, width + 1] = INF
    for i in range(top, height):
        above, cur = d[_slot(i - 1, keep)], d[_slot(i, keep), 1 : width + 1]
        _from_above(cur, above[:width], above[1 : width + 1], above[2:], labels[i], ids[0], axial, diagonal)
        for k in ids[1:]:
            _seed(cur, labels[i], k)


@njit(nogil=True, error_model="numpy")
def _up(d, drive_cols, i, stop, axial, diagonal):
    """Rows i to i - 3 (not above ``stop``) of the sweep up, then their scans, together, on the columns
    that span their drive columns, where the distances are then final. The scan right stops at the
    last of them; past it, the scan left reads the values from before, path lengths too."""
    width = d.shape[1] - 2
    first, last = width, 0
    for r in range(i, max(i - 4, stop - 1), -1):
        _from_below(d[r + 1, 1 : width + 1], d[r + 2, :width], d[r + 2, 1 : width + 1], d[r + 2, 2:], axial, diagonal)
        if drive_cols[r, 0] <= drive_cols[r, 1]:
            first, last = min(first, drive_cols[r, 0]), max(last, drive_cols[r, 1] + 1)
    if first < last:
        a, b, c, e = d[i + 1], d[max(i - 1, stop) + 1], d[max(i - 2, stop) + 1], d[max(i - 3, stop) + 1]
        _scan(a[1 : last + 1], b[1 : last + 1], c[1 : last + 1], e[1 : last + 1], axial)
        _scan(a[width : first : -1], b[width : first : -1], c[width : first : -1], e[width : first : -1], axial)


@njit(cache=True, nogil=True, error_model="numpy")
def chamfer(d, labels, ids, axial, diagonal):
    """All the sweeps over the whole image."""
    height, width = labels.shape
    _down(d, labels, ids, 0, 0, axial, diagonal)
    every = np.empty((height, 2), np.int64)
    every[:, 0], every[:, 1] = 0, width - 1
    for i in range(height - 1, -1, -4):
        _up(d, every, i, 0, axial, diagonal)


@njit(nogil=True, error_model="numpy")
def _penalty(acc, dist, c_b, scale):
    for j in range(acc.shape[0]):
        x = np.float32(dist[j]) * scale
        acc[j] -= c_b / (x * x)


@njit(nogil=True, error_model="numpy")
def _reward(acc, dist, ta, tb, tc, shift):
    middle, low = len(tb) - 1, (1 << LO_BITS) - 1
    for j in range(acc.shape[0]):
        v = dist[j]
        acc[j] += np.float32(ta[v >> shift] * tb[(v >> LO_BITS) & middle] * tc[v & low])


@njit(cache=True, nogil=True, error_model="numpy")
def distance_terms(d, labels, ids, top, drive_top, drive_cols, c_b, exp_tables, axial, diagonal, scale, acc):
    """One class: the sweep down from ``top`` (above the class and the drive rows), the sweep up to
    the first drive row with the scans on the drive columns, then into ``acc`` on each drive row,
    once final, - c_b / D^2 or, with ``c_b`` 0 (the interest set), + e^(1 - c_c D) = ta[whole pixels]
    tb[middle bits] tc[low bits]."""
    height = labels.shape[0]
    _down(d, labels, ids, top, drive_top, axial, diagonal)
    ta, tb, tc = exp_tables
    shift = LO_BITS + int(np.log2(len(tb)))
    for i in range(height - 1, drive_top - 1, -4):
        _up(d, drive_cols, i, drive_top, axial, diagonal)
        for r in range(i, max(i - 4, drive_top - 1), -1):
            first, last = drive_cols[r, 0], drive_cols[r, 1] + 1
            if first < last and c_b != 0:
                _penalty(acc[r, first:last], d[r + 1, first + 1 : last + 1], c_b, scale)
            elif first < last:
                _reward(acc[r, first:last], d[r + 1, first + 1 : last + 1], ta, tb, tc, shift)


@njit(nogil=True, error_model="numpy")
def _rectified(out, acc, depth, here, z_min, z_max, c_d):
    for j in range(out.shape[0]):
        z = depth[j]
        if here[j] and z >= z_min and z <= z_max:
            out[j] = max(acc[j] + c_d * z, np.float32(0.0))


@njit(cache=True, nogil=True, error_model="numpy")
def depth_term(depth, trav, drive_cols, top, bottom, z_min, z_max, c_d, acc, out):
    """+ c_d z_i and the rectification, into ``out`` on the drive pixels of rows top..bottom."""
    for i in range(top, bottom + 1):
        first, last = drive_cols[i, 0], drive_cols[i, 1] + 1
        if first < last:
            _rectified(out[i, first:last], acc[i, first:last], depth[i, first:last], trav[i + 1, first + 1 :],
                       z_min, z_max, c_d)
