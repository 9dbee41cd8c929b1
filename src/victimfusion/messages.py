"""Messages in and out of the world model, and their JSON-lines codecs.

Inputs (one JSON object per line, SI units, seconds for stamps; see DESIGN.md):

* :class:`FeatureBatch`: the features of one type that one detector found in
  one sensor view, sent even when it holds no features ("the sensor looked
  and saw nothing" lowers a track's probability, thesis 4.3.2).
* :class:`Verification`: an operator adds a verification feature
  (``verified_victim``, ``false_victim``; thesis 4.6) or deletes one by id.

Outputs: :class:`TrackSnapshot` and :class:`ObjectSnapshot`, written as
``tracks.json`` and ``objects.json``.

Validation happens here, at the boundary: a non-finite number, a negative
radius, a probability outside (0, 1), a missing field or invalid JSON raises
:class:`~victimfusion.errors.MessageError` naming the field and the value.
Whether a feature type is known is checked by the world model, which has the
config.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    ValidationError,
    field_validator,
    model_validator,
)

from .errors import MessageError
from .validation import describe_validation_error

#: Names of feature and object types: lower-case snake case (DESIGN.md).
TYPE_NAME_PATTERN = r"^[a-z][a-z0-9_]*$"

#: Coordinates and lengths beyond these are rejected: they are not a place in
#: a rescue robot's map, and their squares would overflow distance computations.
MAX_COORDINATE_M = 1.0e6
MAX_LENGTH_M = 1.0e4
#: Radii below this (a micrometre) are rejected: 1/radius weights would overflow.
MIN_LENGTH_M = 1.0e-6

Coordinate = Annotated[float, Field(ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M)]
Vec3 = tuple[Coordinate, Coordinate, Coordinate]
Quaternion = tuple[float, float, float, float]
Length = Annotated[float, Field(ge=MIN_LENGTH_M, le=MAX_LENGTH_M)]


class _Message(BaseModel):
    # Unknown keys are ignored so a newer sender does not break an older
    # receiver; every known key is checked strictly.
    model_config = ConfigDict(frozen=True, extra="ignore", allow_inf_nan=False)


class FrustumFov(_Message):
    """A camera's field of view: a pyramid along the sensor's x axis (REP-103).

    Angles are full widths; ranges are distances along the x axis (near and
    far planes), in metres.
    """

    kind: Literal["frustum"] = "frustum"
    h_fov_deg: float = Field(gt=0.0, le=360.0)
    v_fov_deg: float = Field(gt=0.0, le=180.0)
    min_range: float = Field(default=0.0, ge=0.0, le=MAX_LENGTH_M)
    max_range: Length


class SphereFov(_Message):
    """A field of view that is a ball around the sensor (microphones, CO2)."""

    kind: Literal["sphere"] = "sphere"
    radius: Length


FieldOfView = Annotated[FrustumFov | SphereFov, Field(discriminator="kind")]


class SensorView(_Message):
    """Where a sensor was and what it could see when it produced a batch.

    ``position``/``orientation`` are the sensor's pose in ``map`` (REP-103
    body convention, x forward; quaternion x, y, z, w). Without ``fov`` the
    batch updates only the tracks it assigns features to.
    """

    frame: str = "sensor"
    position: Vec3 = (0.0, 0.0, 0.0)
    orientation: Quaternion = (0.0, 0.0, 0.0, 1.0)
    fov: FieldOfView | None = None

    @field_validator("orientation")
    @classmethod
    def _unit_quaternion(cls, q: Quaternion) -> Quaternion:
        norm = math.hypot(*q)  # no overflow for huge components
        if not norm > 1e-6:
            raise ValueError("a quaternion (x, y, z, w) of non-zero length is required")
        return tuple(c / norm for c in q)  # type: ignore[return-value]


class Feature(_Message):
    """One detected life sign: a position in ``map`` and a radius in metres."""

    position: Vec3
    radius: Length
    text: str | None = None


def _no_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("a number of seconds is required, not true/false")
    return value


Stamp = Annotated[float, BeforeValidator(_no_bool)]


class FeatureBatch(_Message):
    """The features of one type found by one detector in one sensor view."""

    stamp: Stamp
    detector: str = Field(min_length=1)
    feature_type: str = Field(pattern=TYPE_NAME_PATTERN)
    sensor: SensorView = Field(default_factory=SensorView)
    p_seen: float = Field(gt=0.0, lt=1.0)
    p_unseen: float = Field(gt=0.0, lt=1.0)
    features: tuple[Feature, ...] = ()


class VerificationAction(_Message):
    """An operator's verification: ``add`` a verification feature or ``delete`` one by id.

    ``add`` places the verification feature at ``position`` with ``radius``, or
    on a found object: ``object`` names it (``"object/2"``) and lends its
    position and radius.
    """

    action: Literal["add", "delete"]
    type: str | None = Field(default=None, pattern=TYPE_NAME_PATTERN)
    position: Vec3 | None = None
    radius: Length | None = None
    object: str | None = None
    id: str | None = None

    @model_validator(mode="after")
    def _fields_for_action(self) -> VerificationAction:
        if self.action == "add":
            if self.type is None:
                raise ValueError("action 'add' needs type")
            if self.object is None:
                missing = [k for k in ("position", "radius") if getattr(self, k) is None]
                if missing:
                    raise ValueError(
                        f"action 'add' needs {' and '.join(missing)}, or the object to verify"
                    )
        elif self.id is None:
            raise ValueError("action 'delete' needs the id of a verification track")
        return self


class Verification(_Message):
    """A verification message as it appears in the stream (thesis 4.6)."""

    stamp: Stamp
    verification: VerificationAction


Message = FeatureBatch | Verification

_FEATURE_BATCH_KEYS = "stamp, detector, feature_type, sensor, p_seen, p_unseen, features"


def parse_message(data: Any) -> Message:
    """Turn a decoded JSON object (or a message object) into a validated message.

    Raises:
        MessageError: the object is not a valid FeatureBatch or Verification.
    """
    if isinstance(data, FeatureBatch | Verification):
        return data
    if not isinstance(data, dict):
        raise MessageError(
            f"a message must be a JSON object, got {type(data).__name__}: {str(data)[:80]}"
        )
    if "verification" in data:
        model: type[_Message] = Verification
        kind = "Verification"
    elif "features" in data or "feature_type" in data:
        model = FeatureBatch
        kind = "FeatureBatch"
    else:
        raise MessageError(
            "unknown message: expected a FeatureBatch (keys "
            f"{_FEATURE_BATCH_KEYS}) or a Verification (keys stamp, verification); "
            f"got keys {sorted(data)}"
        )
    try:
        return model.model_validate(data)  # type: ignore[return-value]
    except ValidationError as exc:
        raise MessageError(f"invalid {kind}: {describe_validation_error(exc)}") from None


def parse_line(line: str) -> Message:
    """Parse one JSON line of a stream.

    Raises:
        MessageError: invalid JSON or an invalid message.
    """
    try:
        data = json.loads(line)
    except json.JSONDecodeError as exc:
        raise MessageError(f"invalid JSON: {exc.msg} at column {exc.colno}") from None
    except RecursionError:
        raise MessageError("invalid JSON: nested too deeply") from None
    return parse_message(data)


def message_to_dict(message: Message) -> dict[str, Any]:
    """The JSON form of a message (the inverse of :func:`parse_message`)."""
    return message.model_dump(mode="json", exclude_none=False)


# --------------------------------------------------------------------------- outputs


@dataclass(frozen=True)
class TrackSnapshot:
    """A feature track as published (``tracks.json``)."""

    id: str
    feature_type: str
    position: Vec3
    radius: float
    probability: float
    n_features: int
    n_visible: int
    text: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "feature_type": self.feature_type,
            "position": list(self.position),
            "radius": self.radius,
            "probability": self.probability,
            "n_features": self.n_features,
            "n_visible": self.n_visible,
            "text": self.text,
        }


@dataclass(frozen=True)
class ObjectSnapshot:
    """A fused, classified object as published (``objects.json``).

    ``scores`` holds the score of every object type (eq. 4.29); ``type`` is
    the best of them. ``tracks`` lists the ids of the object's feature tracks.
    """

    id: str
    type: str
    position: Vec3
    radius: float
    probability: float
    scores: dict[str, float] = field(default_factory=dict)
    tracks: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "type": self.type,
            "position": list(self.position),
            "radius": self.radius,
            "probability": self.probability,
            "scores": dict(self.scores),
            "tracks": list(self.tracks),
        }
