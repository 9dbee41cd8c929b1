"""The cost of adding a track to an object (eq. 4.21), chosen as ``fusion.cost: {method: NAME}``.

* ``distance`` (the thesis): the distance in metres.
* ``mahalanobis`` (not in the thesis): ``penalty_no_feature * d_M / gate``.

Each is a :class:`FusionCostMethod`: :meth:`~FusionCostMethod.add_cost`
(the cost of adding a track of a type the object does not hold yet; a second
track of a held type always costs metres) and
:meth:`~FusionCostMethod.reach_factor` (kappa, so the search can bound
distances by costs). The search's inner loop
(:func:`victimfusion.fusion.hypothesis.add_cost`) returns the metres itself for
``distance`` and asks the class of any other method; it hands over the
:class:`~victimfusion.fusion.hypothesis.FusionRules` (``cost_settings`` holds
the method's settings).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal

from pydantic import Field

from ..registry import Component, ComponentSettings, Registry
from ..settings.types import Number

if TYPE_CHECKING:
    from .hypothesis import FusionRules, FusionTrack, Hypothesis

__all__ = ["FUSION_COST", "DistanceCost", "FusionCostMethod", "MahalanobisCost"]

#: The fusion costs by name (the config's ``fusion.cost.method``).
FUSION_COST: Registry[FusionCostMethod] = Registry("fusion cost", default="distance")


class FusionCostMethod(Component):
    """A cost of adding a track to an object (eq. 4.21). The base is the thesis' metres."""

    @staticmethod
    def add_cost(rules: FusionRules, h: Hypothesis, track: FusionTrack, d: float) -> float:
        """The cost of adding ``track`` (of a type ``h`` does not hold) at distance ``d``."""
        return d

    @staticmethod
    def reach_factor(rules: FusionRules, tracks: Sequence[FusionTrack]) -> float:
        """kappa: every cost of adding one of ``tracks`` is at least distance / kappa."""
        return 1.0


class DistanceCost(ComponentSettings):
    """The thesis' cost of adding a track (eq. 4.21): the distance in metres."""

    method: Literal["distance"] = Field(
        default="distance", description="distance: the thesis' metres (eq. 4.21)."
    )


class MahalanobisCost(ComponentSettings):
    """Adding a track costs ``penalty_no_feature * d_M / gate`` (not in the thesis).

    ``d_M`` is the distance between the object's position so far and the track
    in standard deviations of their uncertainty (each track's position
    variance plus its radius squared), as Hector's object tracker gates; a
    track ``gate`` sigmas away costs what an empty slot costs (eq. 4.22).
    """

    method: Literal["mahalanobis"] = Field(
        description="mahalanobis: the distance in standard deviations of the tracks' "
        "uncertainty, scaled by penalty_no_feature / gate."
    )
    gate: Number = Field(
        default=2.0, gt=0.0, le=100.0,
        description="Standard deviations at which adding a track costs what an empty slot costs "
        "(penalty_no_feature, eq. 4.22; > 0, at most 100).",
    )


@FUSION_COST.register
class Distance(FusionCostMethod):
    """Eq. 4.21: the distance in metres."""

    name = "distance"
    Settings = DistanceCost


@FUSION_COST.register
class Mahalanobis(FusionCostMethod):
    """The distance in standard deviations over ``gate``, times ``penalty_no_feature``.

    ``d_M = d / sqrt(sigma_h^2 + sigma_track^2)``; sigma^2 of a track is its
    position variance plus its radius squared, sigma_h^2 that of the
    hypothesis' weighted mean (sum w^2 sigma^2 / (sum w)^2). The gate is the
    rules' ``mahalanobis_gate`` (``fusion.cost.gate``).
    """

    name = "mahalanobis"
    Settings = MahalanobisCost

    @staticmethod
    def add_cost(rules: FusionRules, h: Hypothesis, track: FusionTrack, d: float) -> float:
        var = h.sum_w2_spread / (h.sum_weight * h.sum_weight) + track.spread
        if var <= 0.0:
            return 0.0 if d == 0.0 else math.inf
        return rules.penalty_no_feature * (d / math.sqrt(var)) / rules.mahalanobis_gate

    @staticmethod
    def reach_factor(rules: FusionRules, tracks: Sequence[FusionTrack]) -> float:
        # sigma_h^2 of a weighted mean never exceeds the largest track spread
        top = max(t.spread for t in tracks)
        pnf = rules.penalty_no_feature
        return math.inf if pnf <= 0.0 else math.sqrt(2.0 * top) * rules.mahalanobis_gate / pnf
