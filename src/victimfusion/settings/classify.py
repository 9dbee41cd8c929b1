"""The settings of classification (4.5): the object types and the method.

``object_types.<name>`` (Table 4.1's weights, and the evidence method's
presences, prior and attribute bands) and ``classify`` (the method, by name
from :data:`victimfusion.classify.CLASSIFY`).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from ..classify import CLASSIFY
from .types import MIN_WEIGHT, Color, Number, SettingsModel, Weight

__all__ = ["AttributeBand", "ClassifyConfig", "ObjectTypeConfig"]

Presence = Annotated[Number, Field(gt=0.0, lt=1.0)]


class AttributeBand(SettingsModel):
    """The values a physical attribute takes for an object type (beyond 4.5).

    Inside ``[min, max]`` the attribute says nothing; outside, its log
    likelihood falls as a Gaussian tail, ``-0.5 * (excess / sigma)^2``.
    """

    min: Number = Field(
        ge=-1e4, le=1e4,
        description="Lowest value of the band, in the attribute's unit (°C, m; -1e4 to 1e4).",
    )
    max: Number = Field(
        ge=-1e4, le=1e4,
        description="Highest value of the band, in the attribute's unit (at least min; to 1e4).",
    )
    sigma: Number = Field(
        gt=0.0, le=1e4,
        description="Width of the Gaussian tail outside the band, in the attribute's unit (> 0).",
    )

    @model_validator(mode="after")
    def _ordered(self) -> AttributeBand:
        if self.max < self.min:
            raise ValueError(f"max ({self.max}) is below min ({self.min})")
        return self


class ObjectTypeConfig(SettingsModel):
    """One object type and its weight per feature type (Table 4.1)."""

    weights: dict[str, Weight] = Field(
        description="Table 4.1: the weight of each feature type for this type (eq. 4.29; "
        "a feature type left out weighs 0; each 0 or 1e-6 to 1e6 in size, at least one positive).",
    )
    color: Color = Field(
        default=(1.0, 1.0, 1.0),
        description="RGB colour of this type's objects in markers and reports, each in [0, 1].",
    )
    presence: dict[str, Presence] = Field(
        default_factory=dict,
        description="pi_o,X of eq. E1 (classify.method evidence): the chance that an object of "
        "this type carries each feature type (0 < p < 1); a type left out takes 0.9 when its "
        "Table 4.1 weight is positive, 0.3 when it is 0 and 0.05 when negative.",
    )
    prior: Number = Field(
        default=1.0, gt=0.0,
        description="The relative prior of this type in eq. E2 (classify.method evidence; > 0).",
    )
    attributes: dict[Literal["temperature_c", "size_m"], AttributeBand] = Field(
        default_factory=dict,
        description="Physical attributes (classify.method evidence): the band of each attribute "
        "(temperature_c of its heat, size_m of its face) an object of this type has; an "
        "attribute left out says nothing about the type.",
    )
    optional: tuple[str, ...] = Field(
        default=(),
        description=(
            "Feature types an object of this type need not show (a victim's motion, voice, "
            "CO2 beyond the sensor's reach, a hole): looks that do not see them never count "
            "against the type (classify.method evidence; asymmetric evidence)."
        ),
    )

    def presence_of(self, feature_type: str) -> float:
        """pi_o,X: the configured presence, or 0.9 / 0.3 / 0.05 by the Table 4.1 weight's sign."""
        p = self.presence.get(feature_type)
        if p is not None:
            return p
        w = self.weights.get(feature_type, 0.0)
        return 0.9 if w > 0.0 else 0.3 if w == 0.0 else 0.05

    @model_validator(mode="after")
    def _has_positive_weight(self) -> ObjectTypeConfig:
        tiny = {k: w for k, w in self.weights.items() if w != 0.0 and abs(w) < MIN_WEIGHT}
        if tiny:
            raise ValueError(
                f"weights must be 0 or at least {MIN_WEIGHT:g} in size (eq. 4.30 divides by "
                f"their sum), got {tiny}"
            )
        if not any(w > 0 for w in self.weights.values()):
            raise ValueError(
                "an object type needs at least one positive weight (eq. 4.30 divides by "
                f"their sum), got {dict(self.weights)}"
            )
        return self


class ClassifyConfig(SettingsModel):
    """How objects are classified (4.5 and beyond).

    ``thesis``: eq. 4.29/4.30 with the Table 4.1 weights. ``evidence``: a
    naive-Bayes score of each object type from detected *and* missing
    evidence (how often a sensor of each feature type could see the object's
    place, and how often it detected the type there); see
    :mod:`victimfusion.classify`.
    """

    method: CLASSIFY.literal() = Field(  # type: ignore[valid-type]
        default="thesis",
        description=f"The classification method, one of {', '.join(CLASSIFY.names())}: thesis "
        "is eq. 4.29/4.30 with the Table 4.1 weights, evidence the posterior of eq. E1/E2 from "
        "detected and missing evidence.",
    )
    evidence_score: Number = Field(
        default=1.5, gt=0.0,
        description="A feature of another type counts as seen at a track's place when the eq. 4.9 "
        "score d / (radius_track + radius_feature) is below this (dimensionless, > 0; 1.5: the "
        "new-track gate of 4.3).",
    )
    possible_victim_at: Number | None = Field(
        default=None,
        gt=0.0,
        le=1.0,
        description=(
            "Operating point for recall (method evidence): an object whose best type is not "
            "one of victim_types but whose victim_types' posteriors sum to at least this is "
            "reported as possible_victim_type, for the operator to look at (0 < p <= 1). "
            "null: the best type as it is."
        ),
    )
    possible_victim_type: str = Field(
        default="possible_victim",
        description="The object type an uncertain place is reported as (possible_victim_at).",
    )
    victim_types: tuple[str, ...] = Field(
        default=("victim", "possible_victim"),
        description="The object types that stand for a person (possible_victim_at).",
    )
