"""Position, radius and probability of an object from its feature tracks (thesis 4.4.1, 4.4.2)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from .hypothesis import FusionTrack


def track_weight(method: str, fusion_weight: float, radius: float) -> float:
    """The weight of a track in an object's position (4.4.1).

    ``sphere`` uses the plain mean (weight 1), ``weighted`` the feature type's
    ``fusion_weight`` (eq. 4.24/4.25), ``inverse_radius`` 1/radius (eq. 4.26).
    """
    if method == "sphere":
        return 1.0
    if method == "weighted":
        return fusion_weight
    if method == "inverse_radius":
        return 1.0 / radius
    raise ValueError(f"unknown object position method {method!r}")


def circumscribed_sphere(tracks: Sequence[FusionTrack]) -> tuple[np.ndarray, float]:
    """Centre = mean of the tracks; radius so large that every track lies inside (4.4.1)."""
    pos = np.array([t.position for t in tracks], dtype=float)
    centre = pos.mean(axis=0)
    radius = max(
        float(np.linalg.norm(p - centre)) + t.radius for p, t in zip(pos, tracks, strict=True)
    )
    return centre, radius


def weighted_mean(tracks: Sequence[FusionTrack]) -> tuple[np.ndarray, float]:
    """Weighted arithmetic mean of positions and radii (eq. 4.24, 4.25) with each track's weight."""
    w = np.array([t.weight for t in tracks], dtype=float)
    pos = np.array([t.position for t in tracks], dtype=float)
    rad = np.array([t.radius for t in tracks], dtype=float)
    return (w[:, None] * pos).sum(axis=0) / w.sum(), float((w * rad).sum() / w.sum())


OBJECT_POSITION_METHODS: dict[str, Callable[[Sequence[FusionTrack]], tuple[np.ndarray, float]]] = {
    "sphere": circumscribed_sphere,
    "weighted": weighted_mean,  # weights = fusion_weight (eq. 4.24/4.25)
    "inverse_radius": weighted_mean,  # weights = 1 / radius (eq. 4.26)
}


def probability_mean(probabilities: Sequence[float]) -> float:
    """Arithmetic mean of the tracks' probabilities (4.4.2)."""
    return math.fsum(probabilities) / len(probabilities)


def probability_max(probabilities: Sequence[float]) -> float:
    """Maximum of the tracks' probabilities (4.4.2)."""
    return max(probabilities)


def probability_combination(probabilities: Sequence[float]) -> float:
    """Combination of all probabilities (eq. 4.27, 4.28), starting at P_0 = 0, rest_0 = 1."""
    p, rest = 0.0, 1.0
    for q in probabilities:
        p = p + rest * q  # eq. 4.27
        rest = rest * (1.0 - q)  # eq. 4.28
    return p


OBJECT_PROBABILITY_METHODS: dict[str, Callable[[Sequence[float]], float]] = {
    "mean": probability_mean,
    "max": probability_max,
    "combination": probability_combination,
}
