"""Position, radius and probability of an object from its feature tracks (thesis 4.4.1, 4.4.2).

Two registries (:mod:`victimfusion.registry`), chosen by name in the config:

* :data:`OBJECT_POSITION` (``fusion.position_method``): ``sphere``,
  ``weighted``, ``inverse_radius``. Each is a class with the weight of a
  track (:meth:`ObjectPosition.weight`, used when the search adds a track)
  and the object's position and radius from its tracks
  (:meth:`ObjectPosition.estimate`).
* :data:`OBJECT_PROBABILITY` (``fusion.probability_method``): ``mean``,
  ``max``, ``combination``, each a class with :meth:`ObjectProbability.combine`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ..registry import Component, ComponentSettings, Registry
from .hypothesis import FusionTrack

__all__ = [
    "OBJECT_POSITION",
    "OBJECT_POSITION_METHODS",
    "OBJECT_PROBABILITY",
    "OBJECT_PROBABILITY_METHODS",
    "circumscribed_sphere",
    "object_position",
    "object_probability",
    "probability_combination",
    "probability_max",
    "probability_mean",
    "track_weight",
    "weighted_mean",
]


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


# ---------------------------------------------------------------------------- position (4.4.1)

#: The object position methods by name (the config's ``fusion.position_method``).
OBJECT_POSITION: Registry[ObjectPosition] = Registry("object position", default="inverse_radius")


class ObjectPosition(Component):
    """An object's position and radius from its tracks (4.4.1).

    ``estimate`` is a plain function of the tracks (a state refers to it by name).
    """

    estimate: ClassVar[Callable[[Sequence[FusionTrack]], tuple[np.ndarray, float]]]

    @staticmethod
    def weight(fusion_weight: float, radius: float) -> float:
        """The weight of a track of this radius and type (its ``fusion_weight``)."""
        return 1.0


class SphereSettings(ComponentSettings):
    """``sphere``: the circumscribed sphere of the tracks (4.4.1)."""

    method: Literal["sphere"] = Field(default="sphere", description="sphere (4.4.1).")


@OBJECT_POSITION.register
class Sphere(ObjectPosition):
    """Centre: the plain mean of the tracks; radius: the sphere holding them all (4.4.1)."""

    name = "sphere"
    Settings = SphereSettings
    estimate = staticmethod(circumscribed_sphere)


class WeightedSettings(ComponentSettings):
    """``weighted``: the mean weighted by the feature types' ``fusion_weight`` (eq. 4.24/4.25)."""

    method: Literal["weighted"] = Field(default="weighted", description="weighted (eq. 4.24).")


@OBJECT_POSITION.register
class Weighted(ObjectPosition):
    """Weighted mean of positions and radii, weighted by ``fusion_weight`` (eq. 4.24/4.25)."""

    name = "weighted"
    Settings = WeightedSettings
    estimate = staticmethod(weighted_mean)

    @staticmethod
    def weight(fusion_weight: float, radius: float) -> float:
        return fusion_weight


class InverseRadiusSettings(ComponentSettings):
    """``inverse_radius``: the mean weighted by 1 / radius (eq. 4.26)."""

    method: Literal["inverse_radius"] = Field(
        default="inverse_radius", description="inverse_radius (eq. 4.26)."
    )


@OBJECT_POSITION.register
class InverseRadius(ObjectPosition):
    """Weighted mean of positions and radii, weights 1 / radius (eq. 4.26)."""

    name = "inverse_radius"
    Settings = InverseRadiusSettings
    estimate = staticmethod(weighted_mean)

    @staticmethod
    def weight(fusion_weight: float, radius: float) -> float:
        return 1.0 / radius


# ---------------------------------------------------------------------------- probability (4.4.2)

#: The object probability methods by name (the config's ``fusion.probability_method``).
OBJECT_PROBABILITY: Registry[ObjectProbability] = Registry(
    "object probability", default="combination"
)


class ObjectProbability(Component):
    """An object's probability from its tracks' probabilities (4.4.2)."""

    combine: ClassVar[Callable[[Sequence[float]], float]]


class MeanSettings(ComponentSettings):
    """``mean``: the arithmetic mean (4.4.2)."""

    method: Literal["mean"] = Field(default="mean", description="mean (4.4.2).")


@OBJECT_PROBABILITY.register
class Mean(ObjectProbability):
    """Arithmetic mean of the tracks' probabilities (4.4.2)."""

    name = "mean"
    Settings = MeanSettings
    combine = staticmethod(probability_mean)


class MaxSettings(ComponentSettings):
    """``max``: the highest probability (4.4.2)."""

    method: Literal["max"] = Field(default="max", description="max (4.4.2).")


@OBJECT_PROBABILITY.register
class Max(ObjectProbability):
    """Maximum of the tracks' probabilities (4.4.2)."""

    name = "max"
    Settings = MaxSettings
    combine = staticmethod(probability_max)


class CombinationSettings(ComponentSettings):
    """``combination``: eq. 4.27/4.28."""

    method: Literal["combination"] = Field(
        default="combination", description="combination (eq. 4.27, 4.28)."
    )


@OBJECT_PROBABILITY.register
class Combination(ObjectProbability):
    """Combination of all probabilities (eq. 4.27, 4.28)."""

    name = "combination"
    Settings = CombinationSettings
    combine = staticmethod(probability_combination)


def object_position(method: str) -> type[ObjectPosition]:
    """The object position class named ``method`` (``fusion.position_method``)."""
    return OBJECT_POSITION[method]


def object_probability(method: str) -> type[ObjectProbability]:
    """The object probability class named ``method`` (``fusion.probability_method``)."""
    return OBJECT_PROBABILITY[method]


def track_weight(method: str, fusion_weight: float, radius: float) -> float:
    """The weight of a track in an object's position (4.4.1), by the position method's name.

    ``sphere`` uses the plain mean (weight 1), ``weighted`` the feature type's
    ``fusion_weight`` (eq. 4.24/4.25), ``inverse_radius`` 1/radius (eq. 4.26).
    """
    try:
        cls = OBJECT_POSITION[method]
    except KeyError:
        raise ValueError(f"unknown object position method {method!r}") from None
    return cls.weight(fusion_weight, radius)


#: The position functions by name (what a saved state may refer to).
OBJECT_POSITION_METHODS: dict[str, Callable[[Sequence[FusionTrack]], tuple[np.ndarray, float]]] = {
    name: cls.estimate for name, cls in OBJECT_POSITION.classes().items()
}
#: The probability functions by name (what a saved state may refer to).
OBJECT_PROBABILITY_METHODS: dict[str, Callable[[Sequence[float]], float]] = {
    name: cls.combine for name, cls in OBJECT_PROBABILITY.classes().items()
}
