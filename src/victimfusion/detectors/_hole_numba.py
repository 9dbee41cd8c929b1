"""The per-area sums of :func:`victimfusion.detectors.hole.find_holes` compiled with numba.

The numpy path gathers the pixels of the candidates and of the band around
them (``cv2.findNonZero`` and fancy indexing) and sums them per area with
``np.bincount``; each gather and each sum is a pass over up to a third of
the image. These two loops make one pass each over the image instead, with
the same tests and the same sums in the same (row-major) order, so the
results are identical to the numpy path (``tests/detectors/test_hole.py``
compares them frame by frame on noisy depth).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def area_sums(labels, depth, n):  # pragma: no cover - jitted
    """Area, bounding box, coordinate sums and depth sum of every label above 1.

    Label 0 is the non-low pixels and 1 the areas touching the image border
    (see ``find_holes``); their rows stay zero.

    Returns:
        ``area`` (int64), ``x``, ``y``, ``x_end``, ``y_end`` (int64; ``w``/``h``
        and 0 where a label has no pixel), ``sum_u``, ``sum_v``, ``sum_depth``
        (float64).
    """
    h, w = labels.shape
    area = np.zeros(n, np.int64)
    x = np.full(n, w, np.int64)
    y = np.full(n, h, np.int64)
    x_end = np.zeros(n, np.int64)
    y_end = np.zeros(n, np.int64)
    sum_u = np.zeros(n, np.float64)
    sum_v = np.zeros(n, np.float64)
    sum_depth = np.zeros(n, np.float64)
    for r in range(h):
        for c in range(w):
            lab = labels[r, c]
            if lab <= 1:
                continue
            area[lab] += 1
            if c < x[lab]:
                x[lab] = c
            if c > x_end[lab]:
                x_end[lab] = c
            if r < y[lab]:
                y[lab] = r
            y_end[lab] = r  # rows only grow
            sum_u[lab] += c
            sum_v[lab] += r
            sum_depth[lab] += np.float64(depth[r, c])
    return area, x, y, x_end, y_end, sum_u, sum_v, sum_depth


@numba.njit(cache=True, nogil=True)
def paint(labels, values):  # pragma: no cover - jitted
    """The image of ``values[label]`` of every pixel (the candidates' label image)."""
    h, w = labels.shape
    out = np.empty((h, w), values.dtype)
    for r in range(h):
        for c in range(w):
            out[r, c] = values[labels[r, c]]
    return out


@numba.njit(cache=True, nogil=True)
def rim_sums(
    labels, cand, outer, near3, near5, low, known, depth, inside, min_depth_difference_m, n
):  # pragma: no cover - jitted
    """The border and rim sums of every candidate (steps (1)-(3) of ``find_holes``).

    Over the pixels around a candidate (``outer`` > 0, ``cand`` == 0):

    * border pixels (``near3`` > 0, known, not low), less the specks inside an
      area: how many, and how many are a jump of ``min_depth_difference_m``
      to a 4-neighbour;
    * ring pixels (``near5`` == 0): how many, how many are a valid surface
      that much nearer than the candidate, the sum of those depths, and the
      count, sum and sum of squares of the valid ring depths.

    Returns:
        ``n_known``, ``n_jump``, ``n_ring``, ``n_down``, ``n_valid`` (int64) and
        ``near_sum``, ``ring_sum``, ``ring_sq`` (float64).
    """
    h, w = cand.shape
    jump_min = np.float32(min_depth_difference_m)  # the numpy path compares in float32
    n_known = np.zeros(n, np.int64)
    n_jump = np.zeros(n, np.int64)
    n_ring = np.zeros(n, np.int64)
    n_down = np.zeros(n, np.int64)
    n_valid = np.zeros(n, np.int64)
    near_sum = np.zeros(n, np.float64)
    ring_sum = np.zeros(n, np.float64)
    ring_sq = np.zeros(n, np.float64)
    for r in range(h):
        for c in range(w):
            lab = outer[r, c]
            if lab == 0 or cand[r, c] != 0:
                continue
            d = depth[r, c]
            b = near3[r, c]
            if b > 0 and known[r, c] and low[r, c] == 0:
                # A speck of noisy gradient inside an area (the area on all four
                # sides, 3 px away) is no part of its border.
                speck = (
                    labels[max(r - 3, 0), c] == b
                    and labels[min(r + 3, h - 1), c] == b
                    and labels[r, max(c - 3, 0)] == b
                    and labels[r, min(c + 3, w - 1)] == b
                )
                if not speck:
                    jump = np.float32(0.0)
                    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                        rr = min(max(r + dr, 0), h - 1)
                        cc = min(max(c + dc, 0), w - 1)
                        jump = max(jump, np.float32(abs(depth[rr, cc] - d)))
                    n_known[b] += 1
                    if jump >= jump_min:
                        n_jump[b] += 1
            if near5[r, c] == 0:
                n_ring[lab] += 1
                if d == d:  # a valid reading (NaN: none)
                    d64 = np.float64(d)
                    if inside[lab] - d64 >= min_depth_difference_m:
                        n_down[lab] += 1
                        near_sum[lab] += d64
                    n_valid[lab] += 1
                    ring_sum[lab] += d64
                    ring_sq[lab] += d64 * d64
    return n_known, n_jump, n_ring, n_down, n_valid, near_sum, ring_sum, ring_sq
