"""One-to-one matching of points within a distance (chapter 6's tables, 6.4-6.14).

Both the track and object tables (:mod:`.metrics`) and the victim counts
(:mod:`.victims`) match found things to the ground truth with :func:`match`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["match"]


def match(
    a: Sequence[Sequence[float]],
    b: Sequence[Sequence[float]],
    max_distance: float,
    allowed: np.ndarray | None = None,
    penalty: np.ndarray | None = None,
) -> list[tuple[int, int, float]]:
    """One-to-one matching of points ``a`` to points ``b`` within ``max_distance`` metres.

    Matches as many pairs as possible and, among those matchings, minimises
    the total distance plus ``penalty[i, j]`` (linear assignment); pairs
    farther than ``max_distance`` or not ``allowed[i, j]`` are never matched.

    Returns:
        (index in a, index in b, distance) for every matched pair.
    """
    if len(a) == 0 or len(b) == 0:
        return []
    pa = np.asarray(a, dtype=float).reshape(len(a), -1)
    pb = np.asarray(b, dtype=float).reshape(len(b), -1)
    dist = np.linalg.norm(pa[:, None, :] - pb[None, :, :], axis=2)
    ok = dist <= max_distance
    if allowed is not None:
        ok &= allowed
    if not ok.any():
        return []
    score = dist if penalty is None else dist + penalty
    # A pair that is not allowed costs more than all allowed pairs together, so
    # the assignment first matches as many pairs as possible, then the closest.
    big = 1.0 + 2.0 * float(score[ok].sum())
    cost = np.where(ok, score, big)
    rows, cols = linear_sum_assignment(cost)
    pairs = zip(rows.tolist(), cols.tolist(), strict=True)
    return [(i, j, float(dist[i, j])) for i, j in pairs if ok[i, j]]
