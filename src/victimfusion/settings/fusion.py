"""The settings of object fusion (4.4): penalties, the methods by name, the cost, pair gates.

``fusion`` of the config. ``position_method`` and ``probability_method``
name classes of :data:`victimfusion.fusion.objects.OBJECT_POSITION` and
``OBJECT_PROBABILITY``; ``cost`` is ``{method: NAME, ...}`` of
:data:`victimfusion.fusion.cost.FUSION_COST`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import Field, model_validator

from ..fusion.cost import FUSION_COST, DistanceCost
from ..fusion.objects import OBJECT_POSITION, OBJECT_PROBABILITY
from .types import MAX_WEIGHT, Number, SettingsModel

__all__ = ["FusionConfig", "FusionCost", "ObjectPositionMethod", "ObjectProbabilityMethod"]

ObjectPositionMethod = OBJECT_POSITION.literal()
ObjectProbabilityMethod = OBJECT_PROBABILITY.literal()
FusionCost = FUSION_COST.settings_type()
PairDistance = Annotated[Number, Field(gt=0.0, le=1000.0)]


class FusionConfig(SettingsModel):
    """Object fusion (4.4) and the object's position and probability (4.4.1, 4.4.2)."""

    penalty_no_feature: Number = Field(
        default=0.5, ge=0.0, le=MAX_WEIGHT,
        description="Cost of an empty slot of an object (eq. 4.22), in the cost's unit "
        "(metres for cost distance; 0 to 1e6).",
    )
    penalty_new_object: Number = Field(
        default=1.0, ge=0.0, le=MAX_WEIGHT,
        description="Cost of starting an object (eq. 4.23), in the cost's unit (0 to 1e6).",
    )
    position_method: ObjectPositionMethod = Field(  # type: ignore[valid-type]
        default="inverse_radius",
        description="How an object's position and radius come from its tracks (4.4.1), one of "
        f"{', '.join(OBJECT_POSITION.names())}: sphere the circumscribed sphere, weighted the "
        "mean weighted by fusion_weight (eq. 4.24/4.25), inverse_radius weighted by 1/radius "
        "(eq. 4.26).",
    )
    probability_method: ObjectProbabilityMethod = Field(  # type: ignore[valid-type]
        default="combination",
        description="How an object's probability comes from its tracks' (4.4.2), one of "
        f"{', '.join(OBJECT_PROBABILITY.names())} (combination: eq. 4.27/4.28).",
    )
    interval: Annotated[Number, Field(ge=0.0)] | Literal["never"] = Field(
        default=1.0,
        description="Stream seconds between fusion cycles (s, >= 0), or never (also YAML "
        "false/off): fuse only after a verification and at the end of a stream.",
    )
    max_pair_score: Number | None = Field(
        default=None, gt=0.0,
        description="Pair gate (not in the thesis): tracks of two types share an object only "
        "while d / (r_a + r_b) <= this (dimensionless, > 0); null: the thesis' fixed distance "
        "alone.",
    )
    cost: FusionCost = Field(  # type: ignore[valid-type]
        default=DistanceCost(),
        description="The cost of adding a track (eq. 4.21), {method: NAME, ...its parameters}; "
        f"methods: {', '.join(FUSION_COST.names())}.",
    )
    pair_distances: dict[str, dict[str, PairDistance]] = Field(
        default_factory=dict,
        description="Per pair of feature types, the distance D (m, > 0, at most 1000) at which "
        "adding a track of one to an object holding the other costs an empty slot: cost = "
        "penalty_no_feature * d / D. Symmetric ({face: {heat: 0.3}} is also heat-face); "
        "overrides cost for the pair.",
    )

    @model_validator(mode="before")
    @classmethod
    def _interval_never(cls, data: Any) -> Any:
        if isinstance(data, Mapping) and (data.get("interval", 1.0) is None or
                                          data.get("interval", 1.0) is False):
            data = {**data, "interval": "never"}
        return data

    @property
    def interval_seconds(self) -> float | None:
        """The fusion interval in seconds, None for "never"."""
        return None if self.interval == "never" else float(self.interval)
