"""The cost of adding a track to an object (eq. 4.21), chosen as ``fusion.cost: {method: NAME}``.

* ``distance`` (the thesis): the distance in metres.
* ``mahalanobis`` (not in the thesis): ``penalty_no_feature * d_M / gate``.

The numbers are computed in the search's inner loop
(:func:`victimfusion.fusion.hypothesis.add_cost`, which reads the method's
name and parameters from :class:`~victimfusion.fusion.hypothesis.FusionRules`);
this module holds the names and the documented parameters.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from ..registry import Component, ComponentSettings, Registry
from ..settings.types import Number

__all__ = ["FUSION_COST", "DistanceCost", "MahalanobisCost"]

#: The fusion costs by name (the config's ``fusion.cost.method``).
FUSION_COST: Registry[Component] = Registry("fusion cost", default="distance")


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
class Distance(Component):
    """Eq. 4.21: the distance in metres."""

    name = "distance"
    Settings = DistanceCost


@FUSION_COST.register
class Mahalanobis(Component):
    """The distance in standard deviations over ``gate``, times ``penalty_no_feature``."""

    name = "mahalanobis"
    Settings = MahalanobisCost
