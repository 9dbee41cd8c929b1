"""The settings of one feature type: its tracker (4.3) and its part in fusion (4.4).

``feature_types.<name>`` of the config. The strategies (``position``,
``probability``, ``assignment``) are chosen by name from their registries
(:mod:`victimfusion.tracking.position`, ``probability``, ``assignment``) as
``{method: NAME, ...its parameters}``; the accepted names and each method's
parameters come from there. The flat keys of earlier releases
(``position_method``, ...) are rewritten by :func:`migrate_feature_type`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

from pydantic import Field, model_validator

from ..tracking.assignment import ASSIGNMENT
from ..tracking.position import POSITION
from ..tracking.probability import PROBABILITY
from .types import MAX_WEIGHT, MIN_WEIGHT, Color, Flag, Integer, Number, SettingsModel

__all__ = [
    "COMPONENT_KEYS",
    "DEPRECATED_KEYS",
    "AssignmentSettings",
    "FeatureTypeConfig",
    "MergeConfig",
    "PositionSettings",
    "ProbabilitySettings",
    "migrate_feature_type",
]

PositionSettings = POSITION.settings_type()
ProbabilitySettings = PROBABILITY.settings_type()
AssignmentSettings = ASSIGNMENT.settings_type()
#: The strategies of a feature type, chosen as ``KEY: {method: NAME, ...}`` (4.3).
COMPONENT_KEYS = {"position": POSITION, "probability": PROBABILITY, "assignment": ASSIGNMENT}
#: Flat keys of earlier releases, read with a deprecation message (see migrate_feature_type).
DEPRECATED_KEYS = (
    "position_method",
    "kalman_measurement_variance",
    "probability_method",
    "probability_clamp",
)


class MergeConfig(SettingsModel):
    """Track merging: two tracks of one type that keep agreeing become the older one.

    Two tracks agree while the eq. 4.9 score of their centres,
    ``d / (radius_a + radius_b)``, stays below ``max_score`` (they overlap
    within their own uncertainty); after ``min_duration`` stream seconds of
    agreement the younger is merged into the older.
    """

    max_score: Number = Field(
        default=1.0, gt=0.0,
        description="Eq. 4.9 score d / (radius_a + radius_b) of two same-type tracks' centres "
        "below which they agree (dimensionless, > 0; 1: they overlap within their radii).",
    )
    min_duration: Number = Field(
        default=2.0, ge=0.0,
        description="Stream seconds two tracks must keep agreeing before the younger is merged "
        "into the older (s, >= 0).",
    )


def migrate_feature_type(data: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """Rewrite the flat keys of earlier releases of one feature type into the new form.

    ``position_method`` (+ ``kalman_measurement_variance``) becomes
    ``position: {method: ..., measurement_variance: ...}``, ``probability_method``
    (+ ``probability_clamp``) becomes ``probability: {method: ..., clamp: ...}``.
    An old key wins over a new-form entry in the same mapping (a user's old key
    merged onto the new default); a parameter of a method not chosen (the
    variance of ``mean``) is dropped, as it was never used.

    Returns:
        (the rewritten mapping, one note per old key read: the key and the new form).
    """
    out = dict(data)
    notes: list[str] = []
    if not any(k in out for k in DEPRECATED_KEYS):
        return out, notes
    groups = (
        ("position", "position_method", "kalman_measurement_variance", "kalman",
         "measurement_variance"),
        ("probability", "probability_method", "probability_clamp", "sensor", "clamp"),
    )
    for key, old_method, old_param, param_method, param in groups:
        if old_method not in out and old_param not in out:
            continue
        current = out.get(key)
        new = dict(current) if isinstance(current, Mapping) else (
            {"method": current} if isinstance(current, str) else {}
        )
        read = []
        if old_method in out:
            method = out.pop(old_method)
            read.append(old_method)
            if method not in COMPONENT_KEYS[key]:
                raise ValueError(
                    f"{old_method} = {json.dumps(method, default=str)}: unknown {key} method; "
                    f"accepted: {', '.join(COMPONENT_KEYS[key].names())}"
                )
            if new.get("method") != method:
                new = {"method": method}
        if old_param in out:
            value = out.pop(old_param)
            read.append(old_param)
            chosen = new.get("method", COMPONENT_KEYS[key].default)
            if chosen == param_method:
                if value is None:
                    new.pop(param, None)
                else:
                    new[param] = value
            elif value is not None:
                read[-1] = f"{old_param} (unused by {chosen}, dropped)"
        new = {"method": new.pop("method", COMPONENT_KEYS[key].default), **new}
        out[key] = new
        shown = json.dumps(new, default=str).replace('"', "")
        for old in read:
            notes.append(f"{old} is deprecated; write {key}: {shown}")
    return out, notes



class FeatureTypeConfig(SettingsModel):
    """How one feature type is tracked (4.3) and fused (4.4)."""

    new_track_score: Number = Field(
        default=1.5, gt=0.0, le=MAX_WEIGHT,
        description="Score of the \"new track\" hypothesis (4.3): a feature whose eq. 4.9 score "
        "d / (radius_track + radius_feature) to every track is above this starts a new track "
        "(dimensionless, > 0).",
    )
    assignment: AssignmentSettings = Field(
        default_factory=ASSIGNMENT.default_settings,
        description="How a batch's features are assigned to tracks (Algorithm 1), "
        "{method: NAME, ...its parameters}; a bare name is short for {method: NAME}. "
        f"Methods: {', '.join(ASSIGNMENT.names())}.",
    )
    position: PositionSettings = Field(
        default_factory=POSITION.default_settings,
        description="The track's position estimator (4.3.1), {method: NAME, ...its parameters}; "
        f"a bare name is short for {{method: NAME}}. Methods: {', '.join(POSITION.names())}.",
    )
    probability: ProbabilitySettings = Field(
        default_factory=PROBABILITY.default_settings,
        description="The track's probability method (4.3.2), {method: NAME, ...its parameters}; "
        f"a bare name is short for {{method: NAME}}. Methods: {', '.join(PROBABILITY.names())}.",
    )
    initial_probability: Number = Field(
        default=0.5, gt=0.0, le=1.0,
        description="A new track's probability (0 < p <= 1; below 1 for probability sensor): "
        "the start of the sensor method (4.3.2), the value a static track keeps.",
    )
    deletion_threshold: Number = Field(
        default=0.1, ge=0.0, lt=1.0,
        description="A counted track whose probability falls below this is deleted "
        "(4.3; 0 <= p < 1).",
    )
    min_features: Integer = Field(
        default=3, ge=1, le=1_000_000,
        description="Features a track must be assigned before it counts (is published and "
        "fused); before that it is tentative (1 to 1 000 000).",
    )
    tentative_timeout: Number | None = Field(
        default=60.0, gt=0.0, le=1.0e9,
        description="Stream seconds a tentative track (fewer than min_features features) lives "
        "without a new feature (s, > 0); null keeps it until its probability falls (the thesis).",
    )
    text_match: Flag = Field(
        default=False,
        description="Features are assigned only to tracks with the same text (QR codes).",
    )
    shared: Flag = Field(
        default=False,
        description="A track of this type may belong to several objects (heat, motion: one "
        "warm area can be near two things; 4.4).",
    )
    max_per_object: Integer = Field(
        default=1, ge=1, le=8,
        description="Tracks of this type one object may hold (the slots of Algorithm 2; "
        "QR: 3 codes on one sheet; 1 to 8).",
    )
    exclusive: Flag = Field(
        default=False,
        description="Objects holding a track of this type hold only tracks of this type (QR).",
    )
    verification: Flag = Field(
        default=False,
        description="An operator's verification type (4.6): tracks keep the operator's position, "
        "radius and probability 1, and count from the first feature.",
    )
    fusion_weight: Number = Field(
        default=1.0, ge=MIN_WEIGHT, le=MAX_WEIGHT,
        description="The weight of this type's tracks in a `weighted` object position "
        "(eq. 4.24/4.25; 1e-6 to 1e6).",
    )
    color: Color = Field(
        default=(1.0, 1.0, 1.0),
        description="RGB colour of this type's markers and report entries, each channel in [0, 1].",
    )
    detection_rate: Number = Field(
        default=0.6, gt=0.0, lt=1.0,
        description="d_X of eq. E1 (classify.method evidence): the chance that one look of a "
        "sensor of this type at a place where the feature is detects it (0 < d < 1).",
    )
    false_alarm_rate: Number = Field(
        default=0.05, gt=0.0, lt=1.0,
        description="f_X of eq. E1 (classify.method evidence): the chance that one look detects "
        "the feature where it is not (0 < f < 1).",
    )
    merge: MergeConfig | None = Field(
        default=None,
        description="Same-type tracks that agree for a while become one; null: never (the thesis).",
    )
    founds_object: Flag = Field(
        default=True,
        description=(
            "Whether a track of this type can be the track an object needs that no earlier "
            "object holds (4.4). false for area reports (a CO2 sensor's sphere): they join "
            "objects, and stand alone, but never make another object of tracks already held."
        ),
    )

    @model_validator(mode="before")
    @classmethod
    def _verification_defaults(cls, data: Any) -> Any:
        # A verification feature keeps the operator's position, radius and
        # probability 1 and is its own track from the first feature (4.6).
        if not isinstance(data, Mapping):
            return data
        data, _ = migrate_feature_type(data)
        if data.get("verification"):
            data.setdefault("position", "static")
            data.setdefault("probability", "static")
            data.setdefault("initial_probability", 1.0)
            data.setdefault("min_features", 1)
        for key, registry in COMPONENT_KEYS.items():
            if key in data:
                data[key] = registry.normalise(data[key], key)
        return data

    @property
    def position_method(self) -> str:
        """The name of the position estimator (``position.method``)."""
        return self.position.method

    @property
    def probability_method(self) -> str:
        """The name of the probability method (``probability.method``)."""
        return self.probability.method

    @model_validator(mode="after")
    def _consistent(self) -> FeatureTypeConfig:
        if self.probability.method == "sensor" and self.initial_probability >= 1.0:
            raise ValueError(
                "initial_probability must be below 1 for probability.method sensor: a track "
                "starting at 1 could never lose probability nor be deleted"
            )
        if self.verification:
            wrong = {
                "position.method": (self.position.method, "static"),
                "probability.method": (self.probability.method, "static"),
                "min_features": (self.min_features, 1),
                "max_per_object": (self.max_per_object, 1),
                "shared": (self.shared, False),
            }
            for key, (value, wanted) in wrong.items():
                if value != wanted:
                    raise ValueError(
                        f"a verification type needs {key}: {json.dumps(wanted)} "
                        f"(4.6: the operator's feature is kept as given), got {json.dumps(value)}"
                    )
        return self
