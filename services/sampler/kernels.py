"""Eq. (1)'s per-pixel loops, compiled with numba (``cache=True``: compiled once per machine).

The 3x3 chamfer transform runs in integer fixed point, as OpenCV's does, on ``dist`` (H + 2, W + 2)
int32 with a border of INF. Each row is swept in two loops: the terms from the row before or after
(independent pixels: the loop vectorises) and the scan along the row (a serial chain, with the seed
test off the chain). The obstacle and interest terms are added row by row in the backward sweep, as
soon as a row's distances are final. The row loops get their rows as separate arrays, so that LLVM
can vectorise them (it cannot see two rows of one array as disjoint).
"""

from __future__ import annotations

import numpy as np
from numba import njit

INF = np.int32(1 << 30)  # above every distance (see utility.fixed_point); INF + a step fits in int32
LO_BITS = 10  # the exp tables split a distance into whole pixels and two fields of fraction bits


@njit(cache=True, nogil=True, error_model="numpy")
def fixed_terms(labels, depth, z_min, z_max, traversable, base, out, trav, drive_cols, first_row):
    """U where eq. (1) does not apply (base where depth is valid, else 0), the traversable mask into
    ``trav`` (inside its zero border), each row's first and last drive column and each label's first
    row (-1 where absent). Bottom to top, so that the last row stored is the first; tracking the last
    row as well would cost more here than it saves in the sweeps."""
    height, width = labels.shape
    for i in range(height - 1, -1, -1):
        first, last = width, -1
        for j in range(width):
            label = labels[i, j]
            z = depth[i, j]
            valid = z >= z_min and z <= z_max  # False for NaN
            t = traversable[label]
            trav[i + 1, j + 1] = t
            out[i, j] = base[label] if valid else np.float32(0.0)
            first_row[label] = i
            if valid and t:
                first = min(first, j)
                last = j
        drive_cols[i, 0] = first
        drive_cols[i, 1] = last


@njit(nogil=True, error_model="numpy")
def _from_above(cur, left, mid, right, axial, diagonal):
    for j in range(cur.shape[0]):
        cur[j] = min(np.int32(left[j] + diagonal), np.int32(mid[j] + axial), np.int32(right[j] + diagonal))


@njit(nogil=True, error_model="numpy")
def _from_below(cur, left, mid, right, axial, diagonal):
    for j in range(cur.shape[0]):
        cur[j] = min(cur[j], np.int32(left[j] + diagonal), np.int32(mid[j] + axial), np.int32(right[j] + diagonal))


@njit(nogil=True, error_model="numpy")
def _scan_right(cur, labels, seed, axial):
    t = INF
    for j in range(cur.shape[0]):
        t = min(min(cur[j], seed[labels[j]]), np.int32(t + axial))
        cur[j] = t


@njit(nogil=True, error_model="numpy")
def _scan_left(cur, axial):
    t = INF
    for j in range(cur.shape[0] - 1, -1, -1):
        t = min(cur[j], np.int32(t + axial))
        cur[j] = t


@njit(nogil=True, error_model="numpy")
def _forward(d, labels, seed, top, bottom, axial, diagonal):
    """Rows top..bottom of ``d`` from the seeds (``seed[label]`` 0 on the class, else INF)."""
    width = labels.shape[1]
    d[top] = INF
    d[:, 0] = INF
    d[:, width + 1] = INF
    for i in range(top, bottom + 1):
        _from_above(d[i + 1, 1 : width + 1], d[i, :width], d[i, 1 : width + 1], d[i, 2:], axial, diagonal)
        _scan_right(d[i + 1, 1 : width + 1], labels[i], seed, axial)
    d[bottom + 2] = INF


@njit(nogil=True, error_model="numpy")
def _backward_row(d, i, axial, diagonal):
    width = d.shape[1] - 2
    _from_below(d[i + 1, 1 : width + 1], d[i + 2, :width], d[i + 2, 1 : width + 1], d[i + 2, 2:], axial, diagonal)
    _scan_left(d[i + 1, 1 : width + 1], axial)


@njit(cache=True, nogil=True, error_model="numpy")
def chamfer(d, labels, seed, axial, diagonal):
    """Both sweeps over the whole image."""
    height = labels.shape[0]
    _forward(d, labels, seed, 0, height - 1, axial, diagonal)
    for i in range(height - 1, -1, -1):
        _backward_row(d, i, axial, diagonal)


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
def distance_terms(d, labels, seed, top, drive_top, drive_cols, c_b, exp_tables, axial, diagonal, scale, acc):
    """One class: the forward sweep from ``top`` (above the class and the drive rows: a shortest path
    stays in the bounding box of its ends), the backward one up to the first drive row, then into ``acc`` on each drive row, once final, - c_b / D^2 or, with
    ``c_b`` 0 (the interest set), + e^(1 - c_c D) = ta[whole pixels] tb[middle bits] tc[low bits]."""
    bottom = labels.shape[0] - 1
    _forward(d, labels, seed, top, bottom, axial, diagonal)
    ta, tb, tc = exp_tables
    shift = LO_BITS + int(np.log2(len(tb)))
    for i in range(bottom, drive_top - 1, -1):
        _backward_row(d, i, axial, diagonal)
        first, last = drive_cols[i, 0], drive_cols[i, 1] + 1
        if first < last:
            if c_b != 0:
                _penalty(acc[i, first:last], d[i + 1, first + 1 : last + 1], c_b, scale)
            else:
                _reward(acc[i, first:last], d[i + 1, first + 1 : last + 1], ta, tb, tc, shift)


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
def neighbour_terms(labels, trav, drive_cols, top, bottom, c_a, per_class, acc):
    """c_a k_i into ``acc`` on the drive rows top..bottom: ``c_a`` the one value (the loop
    vectorises) or, with ``per_class``, the table per label."""
    for i in range(top, bottom + 1):
        first, last = drive_cols[i, 0], drive_cols[i, 1] + 1
        if first < last:
            one = np.float32(1.0) if per_class else c_a[0]
            _neighbours(acc[i, first:last], trav[i, first:], trav[i + 1, first:], trav[i + 2, first:], one)
            if per_class:
                _per_class(acc[i, first:last], labels[i, first:last], c_a)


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
