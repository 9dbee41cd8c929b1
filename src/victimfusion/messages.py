"""Messages in and out of the world model, and their JSON-lines codecs.

Inputs (one JSON object per line, SI units, seconds for stamps; see DESIGN.md):

* :class:`FeatureBatch`: the features of one type that one detector found in
  one sensor view, sent even when it holds no features ("the sensor looked
  and saw nothing" lowers a track's probability, thesis 4.3.2).
* :class:`Verification`: an operator adds a verification feature
  (``verified_victim``, ``false_victim``; thesis 4.6) or deletes one by id.

Outputs: :class:`TrackSnapshot` and :class:`ObjectSnapshot`, written as
``tracks.json`` and ``objects.json``.

Validation happens here, at the boundary, and wrong is an error, never a
default: an unknown key at any level, a missing field (``features: []`` and
``"fov": null`` must be said explicitly), a boolean or a string where a number
belongs, a non-finite number, a negative radius, ``min_range >= max_range``,
``p_seen <= p_unseen``, a quaternion of zero length, nesting deeper than
:data:`MAX_NESTING` or an integer longer than :data:`MAX_INT_DIGITS` digits raise
:class:`~victimfusion.errors.MessageError` naming the field and the value.
What needs the config or the stream (a known feature type, the sane band of
``p_seen``/``p_unseen``, how far a stamp may jump) is checked by the world model.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Annotated, Any, Literal

from pydantic import (
    BaseModel,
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

#: Stamps are seconds; beyond this (about 3 000 years) a stamp is in another
#: unit (nanoseconds) or garbage.
MAX_STAMP_S = 1.0e11
#: A valid message nests at most 4 levels (batch > features > feature > position).
MAX_NESTING = 8
#: Integers with more digits are rejected before Python converts them (a
#: 5 000-digit integer costs time and cannot be a coordinate anyway).
MAX_INT_DIGITS = 24
#: Longest accepted strings: names and decoded QR texts.
MAX_NAME_LENGTH = 256
MAX_TEXT_LENGTH = 4096

#: A number: an integer or a float, never true/false or a string ("0.7", "1_000").
Number = Annotated[float, Field(strict=True)]
Coordinate = Annotated[float, Field(strict=True, ge=-MAX_COORDINATE_M, le=MAX_COORDINATE_M)]
Vec3 = tuple[Coordinate, Coordinate, Coordinate]
Quaternion = tuple[Number, Number, Number, Number]
Length = Annotated[float, Field(strict=True, ge=MIN_LENGTH_M, le=MAX_LENGTH_M)]
Probability = Annotated[float, Field(strict=True, gt=0.0, lt=1.0)]
Stamp = Annotated[float, Field(strict=True, ge=0.0, le=MAX_STAMP_S)]
Name = Annotated[str, Field(strict=True, min_length=1, max_length=MAX_NAME_LENGTH)]
TypeName = Annotated[
    str, Field(strict=True, pattern=TYPE_NAME_PATTERN, max_length=MAX_NAME_LENGTH)
]


class _Message(BaseModel):
    # Wrong is an error, never a default: an unknown key ("featurs") is rejected
    # rather than ignored, since ignoring it turns a batch of features into one
    # that "looked and saw nothing".
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class FrustumFov(_Message):
    """A camera's field of view: a pyramid along the sensor's x axis (REP-103).

    Angles are full widths; ranges are distances along the x axis (near and
    far planes), in metres.
    """

    kind: Literal["frustum"] = "frustum"
    h_fov_deg: float = Field(strict=True, gt=0.0, le=360.0)
    v_fov_deg: float = Field(strict=True, gt=0.0, le=180.0)
    min_range: float = Field(default=0.0, strict=True, ge=0.0, le=MAX_LENGTH_M)
    max_range: Length

    @model_validator(mode="after")
    def _ranges_ordered(self) -> FrustumFov:
        if not self.min_range < self.max_range:
            raise ValueError(
                f"min_range ({self.min_range}) must be below max_range ({self.max_range}): "
                "a sensor that sees nothing between them is no field of view"
            )
        return self


class SphereFov(_Message):
    """A field of view that is a ball around the sensor (microphones, CO2)."""

    kind: Literal["sphere"] = "sphere"
    radius: Length


FieldOfView = Annotated[FrustumFov | SphereFov, Field(discriminator="kind")]


class SensorView(_Message):
    """Where a sensor was and what it could see when it produced a batch.

    ``position``/``orientation`` are the sensor's pose in ``map`` (REP-103
    body convention, x forward; quaternion x, y, z, w); both are required (a
    default pose would decay tracks the sensor never looked at). ``fov`` is
    required too: ``"fov": null`` says explicitly that the batch has no field
    of view, so it updates only the tracks it assigns features to.
    """

    frame: Name = "sensor"
    position: Vec3
    orientation: Quaternion
    fov: FieldOfView | None

    @field_validator("orientation")
    @classmethod
    def _unit_quaternion(cls, q: Quaternion) -> Quaternion:
        # Scale by the largest component first: [1e308] * 4 has a finite
        # direction, but its length overflows.
        scale = max(abs(c) for c in q)
        if not scale > 0.0:
            raise ValueError("a quaternion (x, y, z, w) of non-zero length is required")
        scaled = [c / scale for c in q]
        norm = math.hypot(*scaled)
        if not scale * norm > 1e-6:
            raise ValueError("a quaternion (x, y, z, w) of non-zero length is required")
        return tuple(c / norm for c in scaled)  # type: ignore[return-value]


#: Temperatures a thermal image can hold (eq. 4.4: value = C * 10 + 1000 in 16 bits).
MIN_TEMPERATURE_C = -100.0
MAX_TEMPERATURE_C = 6453.5
Temperature = Annotated[
    float, Field(strict=True, ge=MIN_TEMPERATURE_C, le=MAX_TEMPERATURE_C)
]


class Feature(_Message):
    """One detected life sign: a position in ``map`` and a radius in metres.

    Optional physical attributes, where the sensor measures them (absent or
    null: not measured; the thesis' rules ignore them):

    * ``temperature_c`` / ``temperature_max_c``: mean and maximum temperature
      over a heat blob's pixels, degrees Celsius (eq. 4.5); max >= mean.
    * ``size_m``: the metric size of the detected thing (a face's height from
      its box and its depth), metres.
    """

    position: Vec3
    radius: Length
    text: Annotated[str, Field(strict=True, max_length=MAX_TEXT_LENGTH)] | None = None
    temperature_c: Temperature | None = None
    temperature_max_c: Temperature | None = None
    size_m: Length | None = None

    @model_validator(mode="after")
    def _max_above_mean(self) -> Feature:
        t, t_max = self.temperature_c, self.temperature_max_c
        if t is not None and t_max is not None and t_max < t:
            raise ValueError(
                f"temperature_max_c ({t_max}) is below temperature_c ({t}): the maximum "
                "over a blob is at least its mean"
            )
        return self


class FeatureBatch(_Message):
    """The features of one type found by one detector in one sensor view.

    ``features`` is required: a batch that saw nothing says ``"features": []``.
    ``p_seen`` must exceed ``p_unseen`` (eq. 4.19: a detection must raise the
    probability that a miss lowers).
    """

    stamp: Stamp
    detector: Name
    feature_type: TypeName
    sensor: SensorView
    p_seen: Probability
    p_unseen: Probability
    features: tuple[Feature, ...]

    @model_validator(mode="after")
    def _seen_above_unseen(self) -> FeatureBatch:
        if not self.p_seen > self.p_unseen:
            raise ValueError(
                f"p_seen ({self.p_seen}) must be above p_unseen ({self.p_unseen}): a detection "
                "must raise the probability that a miss lowers (eq. 4.19)"
            )
        return self


class VerificationAction(_Message):
    """An operator's verification: ``add`` a verification feature or ``delete`` one by id.

    ``add`` places the verification feature at ``position`` with ``radius``, or
    on a found object: ``object`` names it (``"object/2"``) and lends its
    position and radius.
    """

    action: Literal["add", "delete"]
    type: TypeName | None = None
    position: Vec3 | None = None
    radius: Length | None = None
    object: Name | None = None
    id: Name | None = None

    @model_validator(mode="after")
    def _fields_for_action(self) -> VerificationAction:
        if self.action == "add":
            if self.id is not None:
                raise ValueError("action 'add' takes no id (the world model assigns it)")
            if self.type is None:
                raise ValueError("action 'add' needs type")
            if self.object is None:
                missing = [k for k in ("position", "radius") if getattr(self, k) is None]
                if missing:
                    raise ValueError(
                        f"action 'add' needs {' and '.join(missing)}, or the object to verify"
                    )
        else:
            if self.id is None:
                raise ValueError("action 'delete' needs the id of a verification track")
            given = ("type", "position", "radius", "object")
            extra = [k for k in given if getattr(self, k) is not None]
            if extra:
                raise ValueError(f"action 'delete' takes only id, got also {', '.join(extra)}")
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
    _check_nesting(data)
    if "verification" in data:
        batch_keys = sorted(set(data) & {"features", "feature_type", "detector", "sensor"})
        if batch_keys:
            raise MessageError(
                "a message is either a FeatureBatch or a Verification, not both: it has "
                f"verification and {', '.join(batch_keys)}"
            )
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


def _check_nesting(data: Any) -> None:
    """Reject nesting deeper than MAX_NESTING and integers longer than MAX_INT_DIGITS digits.

    Walks the decoded object without recursion, so no input can exhaust the stack.
    """
    limit = 10**MAX_INT_DIGITS
    stack = [(data, 1)]
    while stack:
        value, depth = stack.pop()
        if depth > MAX_NESTING:
            raise MessageError(
                f"nested deeper than {MAX_NESTING} levels; a valid message nests at most 4"
            )
        for child in value.values() if isinstance(value, dict) else value:
            kind = type(child)
            if kind is float or kind is str or child is None:
                continue
            if isinstance(child, dict | list | tuple):
                stack.append((child, depth + 1))
            elif kind is int and not -limit < child < limit:
                raise MessageError(f"an integer of more than {MAX_INT_DIGITS} digits")


def _parse_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise MessageError(f"invalid JSON: an integer of more than {MAX_INT_DIGITS} digits")
    return int(text)


def parse_line(line: str) -> Message:
    """Parse one JSON line of a stream.

    Raises:
        MessageError: invalid JSON, nesting or integers beyond the limits, or an
            invalid message (NaN and Infinity are read, then rejected naming their field).
    """
    try:
        data = json.loads(line, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise MessageError(f"invalid JSON: {exc.msg} at column {exc.colno}") from None
    except RecursionError:
        raise MessageError(f"invalid JSON: nested deeper than {MAX_NESTING} levels") from None
    return parse_message(data)


def message_to_dict(message: Message) -> dict[str, Any]:
    """The JSON form of a message (the inverse of :func:`parse_message`).

    A feature's optional physical attributes appear only where measured.
    """
    data = message.model_dump(mode="json", exclude_none=False)
    for f in data.get("features", ()):
        for key in _OPTIONAL_FEATURE_KEYS:
            if f.get(key, 0) is None:
                del f[key]
    return data


_OPTIONAL_FEATURE_KEYS = ("temperature_c", "temperature_max_c", "size_m")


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
