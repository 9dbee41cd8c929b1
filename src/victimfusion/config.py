"""The configuration: one YAML file, validated on load.

The built-in default (``defaults/config.yaml``) reproduces the thesis. A
user's file is merged onto it key by key (``null`` removes a default entry,
``inherit: false`` makes the file stand alone). Any problem raises
:class:`~victimfusion.errors.ConfigError` naming the file, the key, the value
and what is accepted.
"""

from __future__ import annotations

import copy
import json
import stat
import warnings
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import ConfigError
from .messages import TYPE_NAME_PATTERN
from .method_settings import method_settings
from .tracking.assignment import ASSIGNMENT
from .tracking.position import POSITION
from .tracking.probability import PROBABILITY
from .validation import describe_validation_error

#: Bounds of weights, scores and penalties: with these no sum, product or ratio
#: of eq. 4.22-4.30 can overflow, so scores are always finite (strict JSON).
MAX_WEIGHT = 1.0e6
MIN_WEIGHT = 1.0e-6

Channel = Annotated[float, Field(ge=0.0, le=1.0)]
Weight = Annotated[float, Field(ge=-MAX_WEIGHT, le=MAX_WEIGHT)]
Color = tuple[Channel, Channel, Channel]  # RGB in [0, 1]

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


class ConfigDeprecationWarning(FutureWarning):
    """A config key of an earlier release was read; the message names the new form."""
ObjectPositionMethod = Literal["sphere", "weighted", "inverse_radius"]
ObjectProbabilityMethod = Literal["mean", "max", "combination"]


class _Config(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class MergeConfig(_Config):
    """Track merging: two tracks of one type that keep agreeing become the older one.

    Two tracks agree while the eq. 4.9 score of their centres,
    ``d / (radius_a + radius_b)``, stays below ``max_score`` (they overlap
    within their own uncertainty); after ``min_duration`` stream seconds of
    agreement the younger is merged into the older.
    """

    max_score: float = Field(default=1.0, gt=0.0)
    min_duration: float = Field(default=2.0, ge=0.0)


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


def _migrate_feature_types(data: Any) -> Any:
    """The config mapping with every feature type's old keys rewritten (warns once per key)."""
    if not isinstance(data, Mapping) or not isinstance(data.get("feature_types"), Mapping):
        return data
    types = {}
    for name, ft in data["feature_types"].items():
        if isinstance(ft, Mapping):
            try:
                ft, notes = migrate_feature_type(ft)
            except ValueError as exc:
                raise ValueError(f"feature_types.{name}.{exc}") from None
            for note in notes:
                warnings.warn(
                    f"feature_types.{name}.{note} (victimfusion config migrate FILE rewrites "
                    "a file)",
                    ConfigDeprecationWarning,
                    stacklevel=2,
                )
        types[name] = ft
    return {**data, "feature_types": types}


def migrate_mapping(data: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """A config file's mapping with every feature type's old flat keys in the new form.

    What ``victimfusion config migrate`` writes; loading either file gives the
    same config.

    Returns:
        (the new mapping, notes ``feature_types.<type>.<old key> is deprecated; write ...``).

    Raises:
        ConfigError: an old key names an unknown method.
    """
    out = dict(data)
    notes: list[str] = []
    types = out.get("feature_types")
    if isinstance(types, Mapping):
        new_types = {}
        for name, ft in types.items():
            if isinstance(ft, Mapping):
                try:
                    ft, ft_notes = migrate_feature_type(ft)
                except ValueError as exc:
                    raise ConfigError(f"feature_types.{name}.{exc}") from None
                notes.extend(f"feature_types.{name}.{n}" for n in ft_notes)
            new_types[name] = ft
        out["feature_types"] = new_types
    return out, notes


class FeatureTypeConfig(_Config):
    """How one feature type is tracked (4.3) and fused (4.4)."""

    new_track_score: float = Field(default=1.5, gt=0.0, le=MAX_WEIGHT)
    # The strategies (4.3.1, 4.3.2, Algorithm 1), each {method: NAME, ...its parameters}.
    assignment: AssignmentSettings = Field(default_factory=ASSIGNMENT.default_settings)
    position: PositionSettings = Field(default_factory=POSITION.default_settings)
    probability: ProbabilitySettings = Field(default_factory=PROBABILITY.default_settings)
    initial_probability: float = Field(default=0.5, gt=0.0, le=1.0)
    deletion_threshold: float = Field(default=0.1, ge=0.0, lt=1.0)
    min_features: int = Field(default=3, ge=1, le=1_000_000)
    # Stream seconds a tentative track (min_features not reached) lives without a
    # new feature; None keeps it until its probability falls (the thesis).
    tentative_timeout: float | None = Field(default=60.0, gt=0.0, le=1.0e9)
    text_match: bool = False
    shared: bool = False
    max_per_object: int = Field(default=1, ge=1, le=8)
    exclusive: bool = False
    verification: bool = False
    fusion_weight: float = Field(default=1.0, ge=MIN_WEIGHT, le=MAX_WEIGHT)
    color: Color = (1.0, 1.0, 1.0)
    # Classification with contrary evidence (classify.method: evidence): the
    # chance that one look of a sensor of this type at a place where the
    # feature is detects it, and that it detects it where the feature is not.
    detection_rate: float = Field(default=0.6, gt=0.0, lt=1.0)
    false_alarm_rate: float = Field(default=0.05, gt=0.0, lt=1.0)
    # Same-type tracks that agree for a while become one (None: never, as in the thesis).
    merge: MergeConfig | None = None
    founds_object: bool = Field(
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


class AttributeBand(_Config):
    """The values a physical attribute takes for an object type (beyond 4.5).

    Inside ``[min, max]`` the attribute says nothing; outside, its log
    likelihood falls as a Gaussian tail, ``-0.5 * (excess / sigma)^2``.
    """

    min: float = Field(ge=-1e4, le=1e4)
    max: float = Field(ge=-1e4, le=1e4)
    sigma: float = Field(gt=0.0, le=1e4)

    @model_validator(mode="after")
    def _ordered(self) -> AttributeBand:
        if self.max < self.min:
            raise ValueError(f"max ({self.max}) is below min ({self.min})")
        return self


class ObjectTypeConfig(_Config):
    """One object type and its weight per feature type (Table 4.1)."""

    weights: dict[str, Weight]
    color: Color = (1.0, 1.0, 1.0)
    # Classification with contrary evidence (classify.method: evidence): the
    # chance that an object of this type carries each feature type (pi_o,X);
    # a feature type left out takes 0.9 when its Table 4.1 weight is positive,
    # 0.3 when it is 0 and 0.05 when it is negative. ``prior``: the relative
    # prior of the type.
    presence: dict[str, Annotated[float, Field(gt=0.0, lt=1.0)]] = Field(default_factory=dict)
    prior: float = Field(default=1.0, gt=0.0)
    # Physical attributes (classify.method: evidence): the band of each attribute
    # (temperature_c of its heat, size_m of its face) an object of this type has;
    # an attribute left out says nothing about the type.
    attributes: dict[Literal["temperature_c", "size_m"], AttributeBand] = Field(
        default_factory=dict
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


class DistanceCost(_Config):
    """The thesis' cost of adding a track (eq. 4.21): the distance in metres."""

    method: Literal["distance"] = "distance"


class MahalanobisCost(_Config):
    """Adding a track costs ``penalty_no_feature * d_M / gate`` (not in the thesis).

    ``d_M`` is the distance between the object's position so far and the track
    in standard deviations of their uncertainty (each track's position
    variance plus its radius squared), as Hector's object tracker gates; a
    track ``gate`` sigmas away costs what an empty slot costs (eq. 4.22).
    """

    method: Literal["mahalanobis"]
    gate: float = Field(default=2.0, gt=0.0, le=100.0)


FusionCost = Annotated[DistanceCost | MahalanobisCost, Field(discriminator="method")]


class FusionConfig(_Config):
    """Object fusion (4.4) and the object's position and probability (4.4.1, 4.4.2)."""

    penalty_no_feature: float = Field(default=0.5, ge=0.0, le=MAX_WEIGHT)
    penalty_new_object: float = Field(default=1.0, ge=0.0, le=MAX_WEIGHT)
    position_method: ObjectPositionMethod = "inverse_radius"
    probability_method: ObjectProbabilityMethod = "combination"
    # Stream seconds between fusion cycles, or "never" (also YAML false/off): fuse only
    # after a verification and at the end of a stream (flush).
    interval: Annotated[float, Field(ge=0.0, strict=True)] | Literal["never"] = 1.0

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
    # Pair gate (not in the thesis): tracks of two types share an object only
    # while d / (r_a + r_b) <= this; None = the thesis' fixed distance alone.
    max_pair_score: float | None = Field(default=None, gt=0.0)
    # The cost of adding a track (eq. 4.21): {method: distance} (the thesis) or
    # {method: mahalanobis, gate: 2.0}; see fusion/hypothesis.py, add_cost.
    cost: FusionCost = DistanceCost()
    # Per pair of feature types, the distance D (metres) at which adding a track of
    # one to an object holding the other costs an empty slot: cost = penalty * d / D.
    # Symmetric ({face: {heat: 0.3}} is also heat-face); overrides `cost` for the pair.
    pair_distances: dict[str, dict[str, Annotated[float, Field(gt=0.0, le=1000.0)]]] = Field(
        default_factory=dict
    )


class ClassifyConfig(_Config):
    """How objects are classified (4.5 and beyond).

    ``thesis``: eq. 4.29/4.30 with the Table 4.1 weights. ``evidence``: a
    naive-Bayes score of each object type from detected *and* missing
    evidence (how often a sensor of each feature type could see the object's
    place, and how often it detected the type there); see
    :mod:`victimfusion.classify`.
    """

    method: Literal["thesis", "evidence"] = "thesis"
    # A feature of another type counts as "seen at" a track's place when the
    # eq. 4.9 score d / (radius_track + radius_feature) is below this (1.5:
    # the new-track gate of 4.3, "the same place" for the trackers).
    evidence_score: float = Field(default=1.5, gt=0.0)
    possible_victim_at: float | None = Field(
        default=None,
        gt=0.0,
        le=1.0,
        description=(
            "Operating point for recall (method evidence): an object whose best type is not "
            "one of victim_types but whose victim_types' posteriors sum to at least this is "
            "reported as possible_victim_type, for the operator to look at. None: the best "
            "type as it is."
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


class MessagesConfig(_Config):
    """What the world model accepts of a stream beyond a message's own form.

    ``probability_band``: ``p_seen`` and ``p_unseen`` of a batch must lie in
    [min, max]; outside it one message moves a track's probability so far
    (``p_unseen: 1e-300``) that a long-confirmed victim is deleted at once.
    ``max_stamp_jump``: seconds a stamp may lie from the stream's time (the
    latest stamp so far), ahead or behind; None accepts any jump.
    """

    probability_band: tuple[float, float] = (0.01, 0.99)
    max_stamp_jump: float | None = Field(default=3600.0, gt=0.0, le=1.0e11)

    @model_validator(mode="after")
    def _band(self) -> MessagesConfig:
        lo, hi = self.probability_band
        if not 0.0 < lo < hi < 1.0:
            raise ValueError(
                f"probability_band must be [min, max] with 0 < min < max < 1, got [{lo}, {hi}]"
            )
        return self


class MapConfig(_Config):
    """The map that the occlusion test casts rays through (4.3, 5.1, 7.1).

    With a map, a track that a wall hides from the sensor is not counted as
    unseen. ``file`` is a ROS ``map_server`` YAML (``kind: grid``) or a binary
    OctoMap ``.bt`` file (``kind: octomap``); a relative path is relative to
    the config file.
    """

    file: str | None = None
    kind: Literal["grid", "octomap"] = "grid"
    floor: float | None = None
    ceiling: float | None = None
    unknown_occludes: bool = False


Topic = Annotated[str, Field(pattern=r"^/[A-Za-z0-9_~/{}\-]*$")]


def _topic_lists(data: Any, keys: tuple[str, ...]) -> Any:
    """One topic name or a list of candidates (the first one the recording has is used)."""
    if not isinstance(data, Mapping):
        return data
    data = dict(data)
    for key in keys:
        value = data.get(key)
        if key in data and value is None:
            data[key] = []
        elif isinstance(value, str):
            data[key] = [value]
    return data


class CameraConfig(_Config):
    """One camera (a sensor head) of a recording: its topics and frame (``victimfusion replay``).

    Every image topic is a list of candidate names; the first one the
    recording holds is used, so one default serves the RealSense ROS 2
    wrapper and the ROS 1 Kinect drivers alike. Images of one camera are
    registered to each other (same size) and paired by stamp within
    ``slop_s`` (as ``message_filters.ApproximateTimeSynchronizer``).
    """

    color: list[Topic] = Field(default_factory=list)
    depth: list[Topic] = Field(default_factory=list)
    thermal: list[Topic] = Field(default_factory=list)
    camera_info: list[Topic] = Field(default_factory=list)
    # A ROS camera-calibration YAML used when the recording has no CameraInfo.
    camera_file: str | None = None
    # The camera's tf frame; None: the images' header.frame_id.
    frame: str | None = Field(default=None, min_length=1)
    # Whether that frame is an optical frame (z forward, REP-103); None: when its
    # name contains "optical" (camera_color_optical_frame, camera_rgb_optical_frame).
    optical: bool | None = None
    slop_s: float = Field(default=0.05, ge=0.0, le=10.0)
    # The detectors run on this camera's frames; None: every configured detector
    # whose images the camera has.
    detectors: list[str] | None = None

    @model_validator(mode="before")
    @classmethod
    def _lists(cls, data: Any) -> Any:
        return _topic_lists(data, ("color", "depth", "thermal", "camera_info"))

    @model_validator(mode="after")
    def _has_an_image(self) -> CameraConfig:
        if not (self.color or self.depth or self.thermal):
            raise ValueError("a camera needs at least one image topic: color, depth or thermal")
        return self

    def topics(self) -> dict[str, list[str]]:
        """The candidate topics by input: ``color``, ``depth``, ``thermal``, ``camera_info``."""
        return {
            "color": list(self.color),
            "depth": list(self.depth),
            "thermal": list(self.thermal),
            "camera_info": list(self.camera_info),
        }


class Co2SensorConfig(_Config):
    """A CO2 sensor of a recording (``victimfusion replay``, thesis 7.1).

    Accepted messages (README, "Replay"): ``std_msgs/msg/Float32`` (``data``
    in ``unit``: ppm or percent by volume; it has no header, so ``frame`` is
    needed and the stamp is the log time) and ``sensor_msgs/msg/FluidPressure``
    (``fluid_pressure`` read as the CO2 partial pressure in Pa: ppm =
    fluid_pressure / ambient_pressure_pa · 10⁶; stamp and frame from its header).
    """

    topic: list[Topic] = Field(min_length=1)
    # The sensor's tf frame; None: the message's header.frame_id (FluidPressure).
    frame: str | None = Field(default=None, min_length=1)
    unit: Literal["ppm", "percent"] = "ppm"
    ambient_pressure_pa: float = Field(default=101325.0, gt=1000.0, le=1.0e7)
    # The detectors run on this sensor's readings; None: every co2 detector.
    detectors: list[str] | None = None

    @model_validator(mode="before")
    @classmethod
    def _lists(cls, data: Any) -> Any:
        return _topic_lists(data, ("topic",))


class AudioSensorConfig(_Config):
    """A microphone (array) of a recording (``audio_common_msgs/msg/AudioData``: ``uint8[] data``).

    The message carries only bytes: the stream's sample rate, sample format
    and channels (interleaved) are given here, and ``frame`` (its tf frame;
    the message has no header, the stamp is the log time of the block's
    message). ``mic_positions`` are the microphones in that frame, metres,
    one per channel (needed for two or more channels: the bearing, 7.1).
    """

    topic: list[Topic] = Field(min_length=1)
    frame: str = Field(min_length=1)
    sample_rate_hz: int = Field(ge=1000, le=384000)
    sample_format: Literal["s16le", "s32le", "f32le"] = "s16le"
    channels: int = Field(default=1, ge=1, le=8)
    mic_positions: list[tuple[float, float, float]] | None = None
    detectors: list[str] | None = None

    @model_validator(mode="before")
    @classmethod
    def _lists(cls, data: Any) -> Any:
        return _topic_lists(data, ("topic",))

    @model_validator(mode="after")
    def _mics(self) -> AudioSensorConfig:
        mics = self.mic_positions
        if mics is None and self.channels > 1:
            raise ValueError(
                f"mic_positions: needed for {self.channels} channels (one [x, y, z] per "
                "channel, metres in the sensor's frame)"
            )
        if mics is not None and len(mics) != self.channels:
            raise ValueError(
                f"mic_positions has {len(mics)} entries for {self.channels} channels; one per "
                "channel"
            )
        if mics is not None and any(abs(c) > 10.0 for m in mics for c in m):
            raise ValueError("mic_positions: within 10 m of the sensor's frame")
        return self


class SensorsConfig(_Config):
    """Which topics of a recording feed the detectors (``victimfusion replay``, 5.3, 5.4).

    ``cameras`` maps a camera's name (written to ``FeatureBatch.sensor.frame``)
    to its topics. A frame's camera pose is looked up in tf at the image stamp
    (``map_frame`` -> the camera frame); a frame whose transform is not known
    yet waits up to ``tf_wait_s`` of stream time and is then dropped and
    counted, never extrapolated.
    """

    cameras: dict[str, CameraConfig | None] = Field(default_factory=dict)
    # Sensors that are not cameras (7.1): CO2 readings and audio blocks.
    co2: dict[str, Co2SensorConfig | None] = Field(default_factory=dict)
    audio: dict[str, AudioSensorConfig | None] = Field(default_factory=dict)
    map_frame: str = Field(default="map", min_length=1)
    tf_topics: list[Topic] = Field(default_factory=lambda: ["/tf"])
    tf_static_topics: list[Topic] = Field(default_factory=lambda: ["/tf_static"])
    map_topics: list[Topic] = Field(default_factory=lambda: ["/map"])
    tf_wait_s: float = Field(default=0.5, ge=0.0, le=60.0)
    # How long moving transforms are kept (tf2's default is 10 s).
    tf_cache_s: float = Field(default=10.0, gt=0.0)

    @model_validator(mode="before")
    @classmethod
    def _lists(cls, data: Any) -> Any:
        return _topic_lists(data, ("tf_topics", "tf_static_topics", "map_topics"))

    @property
    def active_cameras(self) -> dict[str, CameraConfig]:
        """The cameras not removed by a merge (``rgbd: null``)."""
        return {k: v for k, v in self.cameras.items() if v is not None}


class Ros2Config(_Config):
    """ROS 2 on the bus's wire: rmw_zenoh's keys, CDR and tokens (``victimfusion live --ros2``).

    victimfusion joins a ROS 2 system that runs ``rmw_zenoh_cpp`` as node
    ``node``: it subscribes to the cameras' topics of ``sensors.cameras``, tf
    and the map, and publishes ``visualization_msgs/MarkerArray`` and the
    objects (``std_msgs/String``, objects.json). Its own Zenoh session; set
    ``connect`` to rmw_zenoh's router (``tcp/localhost:7447``) on a ROS 2 robot.
    """

    enabled: bool = False
    # ROS_DOMAIN_ID: the first chunk of every key.
    domain_id: int = Field(default=0, ge=0, le=232)
    node: str = Field(default="victimfusion", pattern=r"^[A-Za-z_][A-Za-z0-9_]*$")
    namespace: str = Field(default="/", pattern=r"^/(?:[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_]"
                           r"[A-Za-z0-9_]*)*)?$")
    mode: Literal["peer", "client"] = "peer"
    listen: list[str] = Field(default_factory=list)
    connect: list[str] = Field(default_factory=list)
    markers_topic: str = Field(default="/victimfusion/markers", pattern=r"^(/[A-Za-z0-9_]+)+$")
    objects_topic: str = Field(default="/victimfusion/objects", pattern=r"^(/[A-Za-z0-9_]+)+$")
    # An operator's decision (std_msgs/String, a Verification as JSON) from a ROS 2 station;
    # its answer on verification_result_topic. "" turns verification over ROS 2 off.
    verification_topic: str = Field(default="/victimfusion/verification",
                                    pattern=r"^(?:(/[A-Za-z0-9_]+)+)?$")
    verification_result_topic: str = Field(default="/victimfusion/verification/result",
                                           pattern=r"^(/[A-Za-z0-9_]+)+$")


class BusConfig(_Config):
    """Where the nodes of ``victimfusion live``/``node`` meet (Zenoh, thesis 1.2, 5).

    The defaults never leave the machine: peer mode on loopback with multicast
    scouting off. A robot on a network names its endpoints (or a router).
    """

    # This robot's name: the first chunk of its topics (``<robot>/sensors/...``).
    robot: str = Field(default="robot", pattern=r"^[A-Za-z0-9_-]+$")
    # Zenoh session mode: ``peer`` or ``client`` (to a router).
    mode: Literal["peer", "client"] = "peer"
    # Endpoints this process listens on / connects to (``tcp/127.0.0.1:7447``).
    listen: list[str] = Field(default_factory=list)
    connect: list[str] = Field(default_factory=list)
    # Multicast scouting (off: a test never leaves the machine).
    multicast_scouting: bool = False
    # A node is stale after this long without a status line.
    stale_after_s: float = Field(default=2.0, gt=0.0, le=600.0)
    # Let Zenoh drop images on a congested link (a camera on a slow radio); off:
    # a full link slows the sender down instead, and the detector node's queue
    # (image_queue) keeps the newest frames.
    drop_images_when_congested: bool = False
    # Frames a detector node keeps waiting (images: the newest are kept).
    image_queue: int = Field(default=8, ge=1, le=10000)
    # Messages the world model keeps waiting (features, verifications: drops are
    # counted and reported, never silent).
    feature_queue: int = Field(default=10000, ge=1, le=10_000_000)
    # How long the world model waits for a frame's features before going on.
    frame_timeout_s: float = Field(default=10.0, gt=0.0, le=3600.0)
    # ROS 2 (rmw_zenoh) beside the bus: sensors in, markers and objects out.
    ros2: Ros2Config = Ros2Config()


class OperatorConfig(_Config):
    """The operator's two decisions (4.6): the verification type that confirms a victim
    and the one that rejects an object; every door (console, export, learn) takes them
    from here."""

    confirm: str = Field(default="verified_victim", pattern=TYPE_NAME_PATTERN)
    reject: str = Field(default="false_victim", pattern=TYPE_NAME_PATTERN)


class Config(_Config):
    """The whole configuration of a world model."""

    feature_types: dict[str, FeatureTypeConfig]
    object_types: dict[str, ObjectTypeConfig]
    # The bundled profile this config started from (defaults/ + profile overlay).
    profile: str = "default"
    fusion: FusionConfig = FusionConfig()
    classify: ClassifyConfig = ClassifyConfig()
    messages: MessagesConfig = MessagesConfig()
    map: MapConfig = MapConfig()
    # Detector instances by name (4.2, Table 5.1); validated by victimfusion.detectors.
    detectors: dict[str, dict[str, Any]] = Field(default_factory=dict)
    # Topics of a recording -> the detectors' inputs (victimfusion replay).
    sensors: SensorsConfig = SensorsConfig()
    # Where the nodes meet (victimfusion live, node, nodes).
    bus: BusConfig = BusConfig()
    # The verification types of the operator's decisions (console, export, learn).
    operator: OperatorConfig = OperatorConfig()
    source: str = Field(default="<built-in default>", exclude=True)

    @model_validator(mode="before")
    @classmethod
    def _deprecated_keys(cls, data: Any) -> Any:
        return _migrate_feature_types(data)

    @model_validator(mode="after")
    def _cross_checks(self) -> Config:
        import re

        if not self.feature_types:
            raise ValueError("feature_types: at least one feature type is needed")
        if not self.object_types:
            raise ValueError("object_types: at least one object type is needed")
        named = (("feature_types", self.feature_types), ("object_types", self.object_types))
        for kind, names in named:
            for name in names:
                if not re.match(TYPE_NAME_PATTERN, name):
                    raise ValueError(
                        f"{kind}.{name}: type names are lower-case snake case "
                        "(letters, digits, _; starting with a letter)"
                    )
        for name, det in self.detectors.items():
            ft = det.get("feature_type", det.get("type"))
            if ft is not None and not isinstance(ft, str):
                shown = json.dumps(ft, default=str)
                raise ValueError(
                    f"detectors.{name}.feature_type = {shown[:80]}: must be the name of a "
                    f"feature type: {', '.join(self.feature_types)}"
                )
            if ft is not None and ft not in self.feature_types:
                raise ValueError(
                    f"detectors.{name}.feature_type = {ft!r}: not a feature type of this config; "
                    f"known: {', '.join(self.feature_types)} (add it under feature_types)"
                )
        for a, row in self.fusion.pair_distances.items():
            for b in (a, *row):
                if b not in self.feature_types:
                    raise ValueError(
                        f"fusion.pair_distances.{a}: unknown feature type {b!r}; "
                        f"known: {', '.join(self.feature_types)}"
                    )
            if a in row:
                raise ValueError(
                    f"fusion.pair_distances.{a}.{a}: a pair needs two feature types"
                )
        if self.classify.possible_victim_at is not None:
            wanted = {self.classify.possible_victim_type, *self.classify.victim_types}
            missing = sorted(wanted - set(self.object_types))
            if missing:
                raise ValueError(
                    f"classify.possible_victim_at needs the object type(s) {missing} "
                    f"(classify.possible_victim_type / victim_types); known: "
                    f"{sorted(self.object_types)}"
                )
        verification = [n for n, t in self.feature_types.items() if t.verification]
        for role in ("confirm", "reject"):
            name = getattr(self.operator, role)
            if verification and name not in verification:
                raise ValueError(
                    f"operator.{role} = {name!r}: not a verification type of this config; "
                    f"verification types: {', '.join(verification)}"
                )
        for name, obj in self.object_types.items():
            unknown = sorted(set(obj.weights) - set(self.feature_types))
            if unknown:
                raise ValueError(
                    f"object_types.{name}.weights: unknown feature type(s) {unknown}; "
                    f"known: {sorted(self.feature_types)}"
                )
            unknown = sorted(set(obj.optional) - set(self.feature_types))
            if unknown:
                raise ValueError(
                    f"object_types.{name}.optional: unknown feature type(s) {unknown}; "
                    f"known: {sorted(self.feature_types)}"
                )
        return self

    # ------------------------------------------------------------------ helpers
    def weight(self, object_type: str, feature_type: str) -> float:
        """The Table 4.1 weight of ``feature_type`` for ``object_type`` (0 when unlisted)."""
        return self.object_types[object_type].weights.get(feature_type, 0.0)

    def to_yaml(self) -> str:
        """The effective config as YAML (what ``victimfusion config show`` prints)."""
        data = self.model_dump(mode="json")
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=100)


# ---------------------------------------------------------------------------- loading


#: The bundled profiles: each is ``defaults/config.yaml`` (the thesis' rules,
#: chapter 4) with the overlays named here merged onto it, in order.
PROFILES: dict[str, tuple[str, ...]] = {
    "thesis": (),
    "default": ("profile-default.yaml",),
}
DEFAULT_PROFILE = "default"


def default_config_text(name: str = "config.yaml") -> str:
    """The text of a bundled config file (``config.yaml`` or a profile overlay)."""
    return resources.files("victimfusion").joinpath(f"defaults/{name}").read_text("utf-8")


def profile_mapping(profile: str, source: str = "<built-in default>") -> dict[str, Any]:
    """The bundled config of ``profile``: the thesis base with the profile's overlays.

    Raises:
        ConfigError: ``profile`` is not one of :data:`PROFILES`.
    """
    if profile not in PROFILES:
        raise ConfigError(
            f"{source}: profile = {json.dumps(profile)}: unknown profile; "
            f"known: {', '.join(PROFILES)}"
        )
    data = yaml.safe_load(default_config_text())
    for overlay in PROFILES[profile]:
        data = _merge(data, yaml.safe_load(default_config_text(overlay)))
    data["profile"] = profile
    return data


def _merge(base: Any, override: Any, path: tuple[str, ...] = ()) -> Any:
    """Merge ``override`` onto ``base``: mappings key by key, ``None`` deletes.

    A feature type's strategy (``position``, ``probability``, ``assignment``)
    that names another ``method`` replaces the base's instead: the base's
    parameters belong to the base's method.
    """
    if isinstance(base, dict) and isinstance(override, dict):
        if (
            len(path) == 3
            and path[0] == "feature_types"
            and path[2] in COMPONENT_KEYS
            and override.get("method", base.get("method")) != base.get("method")
        ):
            return copy.deepcopy(override)
        out = copy.deepcopy(base)
        if len(path) == 2 and path[0] == "detectors" and "method" in override:
            # A detector switched to another method: the base's settings of the old
            # method mean nothing to the new one (method_settings).
            kind = override.get("type", base.get("type"))
            before = method_settings(kind, base.get("method"))
            if before != method_settings(kind, override["method"]):
                for key in before - override.keys():
                    out.pop(key, None)
        for key, value in override.items():
            if value is None:
                out.pop(key, None)
            elif key in out:
                out[key] = _merge(out[key], value, (*path, str(key)))
            else:
                out[key] = copy.deepcopy(value)
        return out
    return copy.deepcopy(override)


def config_from_mapping(data: Mapping[str, Any], source: str = "<mapping>") -> Config:
    """Validate an already-merged config mapping.

    Raises:
        ConfigError: naming ``source``, the key, the value and what is accepted.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{source}: the config must be a YAML mapping, got {type(data).__name__}")
    data = {k: v for k, v in data.items() if k != "detectors" or v is not None}
    try:
        config = Config.model_validate({**data, "source": source})
    except ValidationError as exc:
        raise ConfigError(f"{source}: {describe_validation_error(exc, root=Config)}") from None
    if config.detectors:
        # The settings are validated here; the detectors (Haar cascades, ...) are built
        # only by the commands that run them.
        from .detectors.run import validate_detectors

        validate_detectors(config.detectors, source=source)  # raises ConfigError
    return config


#: Limits of a config file: its size, its nesting and the number of nodes its
#: aliases expand to (a 400-byte "billion laughs" file expands to gigabytes).
MAX_CONFIG_BYTES = 4_000_000
MAX_CONFIG_NESTING = 32
MAX_CONFIG_NODES = 200_000


def _check_yaml_graph(node: yaml.Node, path: Path) -> None:
    """Reject circular aliases, nesting deeper than MAX_CONFIG_NESTING and documents
    whose aliases expand to more than MAX_CONFIG_NODES nodes, without expanding them.

    Sizes and depths are memoised per node, so a shared (aliased) node is measured
    once however often it is used.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(node, False)]
    while stack:
        current, done = stack.pop()
        key = id(current)
        children = _children(current)
        if done:
            on_path.discard(key)
            size[key] = 1 + sum(size[id(c)] for c in children)
            depth[key] = 1 + max((depth[id(c)] for c in children), default=0)
            if size[key] > MAX_CONFIG_NODES:
                raise ConfigError(
                    f"{path}: its aliases expand to more than {MAX_CONFIG_NODES} values "
                    "(an alias bomb?); write the values out or use fewer aliases"
                )
            if depth[key] > MAX_CONFIG_NESTING:
                raise ConfigError(
                    f"{path}: nested deeper than {MAX_CONFIG_NESTING} levels "
                    f"(at line {current.start_mark.line + 1})"
                )
            continue
        if key in size:
            continue
        if key in on_path:
            raise ConfigError(
                f"{path}: a circular alias at line {current.start_mark.line + 1}: a value "
                "that contains itself"
            )
        on_path.add(key)
        stack.append((current, True))
        for child in children:
            if id(child) in on_path:
                raise ConfigError(
                    f"{path}: a circular alias at line {child.start_mark.line + 1}: a value "
                    "that contains itself"
                )
            if id(child) not in size:
                stack.append((child, False))


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _read_yaml(path: Path) -> Any:
    """The YAML document of ``path``, with every way a file can be wrong as a ConfigError."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config file: {exc.strerror}") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{path}: is a directory, expected a YAML config file")
    if not stat.S_ISREG(info.st_mode):
        # a FIFO would block, a device never end
        raise ConfigError(f"{path}: not a regular file (a FIFO or device?); expected a YAML file")
    if info.st_size > MAX_CONFIG_BYTES:
        raise ConfigError(
            f"{path}: {info.st_size} bytes; a config file has at most {MAX_CONFIG_BYTES}"
        )
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config file: {exc.strerror}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ConfigError(
            f"{path}: not UTF-8 text ({exc.reason} at byte {exc.start}, line {line}); "
            "save the file as UTF-8"
        ) from None
    try:
        loader = yaml.SafeLoader(text)
    except yaml.YAMLError as exc:  # a character YAML does not allow
        raise ConfigError(f"{path}: invalid YAML: {str(exc)[:200]}") from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_yaml_graph(node, path)
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)[:200]
        raise ConfigError(f"{path}: invalid YAML{where}: {problem}") from None
    except RecursionError:
        raise ConfigError(f"{path}: nested deeper than {MAX_CONFIG_NESTING} levels") from None
    finally:
        loader.dispose()


def _drop_references_to_removed_types(default: dict, user: dict, merged: dict) -> None:
    """A feature type the user removed (``motion: null``) leaves the default's
    weights and detectors for it too; what the user's own file says stays (and
    is reported if it names a type that is gone)."""
    types = merged.get("feature_types")
    if not isinstance(types, dict):
        return
    removed = set(default["feature_types"]) - set(types)
    if not removed:
        return
    user_objects = user.get("object_types")
    user_objects = user_objects if isinstance(user_objects, dict) else {}
    objects = merged.get("object_types")
    for name, obj in (objects.items() if isinstance(objects, dict) else ()):
        if not isinstance(obj, dict) or not isinstance(obj.get("weights"), dict):
            continue
        mine = user_objects.get(name)
        own = mine.get("weights") if isinstance(mine, dict) else None
        own = own if isinstance(own, dict) else {}
        obj["weights"] = {k: v for k, v in obj["weights"].items() if k not in removed or k in own}
        if isinstance(obj.get("optional"), list | tuple):
            own_optional = mine.get("optional") if isinstance(mine, dict) else None
            own_optional = own_optional if isinstance(own_optional, list | tuple) else ()
            obj["optional"] = [
                k for k in obj["optional"] if k not in removed or k in own_optional
            ]
    if isinstance(objects, dict):
        # A default object type whose evidence is gone (the `motion` object type
        # without the motion feature type) goes too.
        for name in list(objects):
            obj = objects[name]
            weights = obj.get("weights") if isinstance(obj, dict) else None
            if (
                name not in user_objects
                and isinstance(weights, dict)
                and not any(isinstance(w, int | float) and w > 0 for w in weights.values())
            ):
                del objects[name]
    user_detectors = user.get("detectors")
    user_detectors = user_detectors if isinstance(user_detectors, dict) else {}
    detectors = merged.get("detectors")
    if isinstance(detectors, dict):
        for name in list(detectors):
            det = detectors[name]
            ft = det.get("feature_type", det.get("type")) if isinstance(det, dict) else None
            if isinstance(ft, str) and ft in removed and name not in user_detectors:
                del detectors[name]


def load_config(path: str | Path | None = None, profile: str | None = None) -> Config:
    """Load the config: a bundled profile, or ``path`` merged onto one.

    The profile is ``profile`` if given, else the file's ``profile:`` key,
    else ``default`` (the improved rules); ``thesis`` is the thesis' rules.

    Args:
        path: a YAML file, or None for the bundled profile alone.
        profile: a name from :data:`PROFILES`, overriding the file's.

    Raises:
        ConfigError: the file is missing, unreadable, not YAML, or invalid,
            or the profile is unknown.
    """
    if path is None:
        name = profile or DEFAULT_PROFILE
        return config_from_mapping(profile_mapping(name), f"<built-in profile {name}>")
    path = Path(path)
    try:
        return _load_user_config(path, profile)
    except ConfigError:
        raise
    except (TypeError, ValueError, RecursionError) as exc:  # never a traceback for a file
        raise ConfigError(
            f"{path}: cannot be used as a config: {type(exc).__name__}: {str(exc)[:200]}"
        ) from None


def _load_user_config(path: Path, profile: str | None) -> Config:
    user = _read_yaml(path)
    if user is None:
        user = {}
    if not isinstance(user, dict):
        raise ConfigError(f"{path}: the config must be a YAML mapping, got {type(user).__name__}")
    chosen = profile or user.get("profile", DEFAULT_PROFILE)
    if not isinstance(chosen, str):
        raise ConfigError(f"{path}: profile = {json.dumps(chosen)}: must be a profile name")
    inherit = user.pop("inherit", True)
    if inherit is True:
        user["profile"] = chosen
        default = profile_mapping(chosen, str(path))
    else:
        default = {}
        if profile is not None:
            user["profile"] = profile
    if not isinstance(inherit, bool):
        raise ConfigError(f"{path}: inherit = {json.dumps(inherit)}: must be true or false")
    merged = _merge(default, user) if inherit else user
    if inherit and isinstance(merged, dict):
        _drop_references_to_removed_types(default, user, merged)
    map_section = merged.get("map") if isinstance(merged, dict) else None
    map_file = map_section.get("file") if isinstance(map_section, dict) else None
    if isinstance(map_file, str) and not Path(map_file).is_absolute():
        merged["map"] = {**merged["map"], "file": str((path.parent / map_file).resolve())}
    sensors = merged.get("sensors") if isinstance(merged, dict) else None
    cameras = sensors.get("cameras") if isinstance(sensors, dict) else None
    for name, cam in (cameras.items() if isinstance(cameras, dict) else ()):
        file = cam.get("camera_file") if isinstance(cam, dict) else None
        if isinstance(file, str) and not Path(file).is_absolute():
            cameras[name] = {**cam, "camera_file": str((path.parent / file).resolve())}
    return config_from_mapping(merged, str(path))


# ---------------------------------------------------------------------------- checks

#: More features than this before a track counts is hours of detections at a
#: camera's frame rate: such a type never reports anything.
MAX_SENSIBLE_MIN_FEATURES = 1000


def config_warnings(config: Config) -> list[str]:
    """Settings that are valid but can never report a victim or never delete a track.

    ``victimfusion config check`` prints them; loading a config does not warn.
    """
    out: list[str] = []
    for name, ft in config.feature_types.items():
        key = f"feature_types.{name}"
        if ft.verification:
            continue
        if ft.min_features > MAX_SENSIBLE_MIN_FEATURES:
            out.append(
                f"{key}.min_features = {ft.min_features}: a track counts only after that many "
                f"features (over {ft.min_features / 30:.0f} s of detections at 30 Hz), so "
                f"{name} tracks will practically never be fused or reported"
            )
        clamp = getattr(ft.probability, "clamp", None)
        if ft.probability_method == "static":
            if ft.initial_probability < ft.deletion_threshold:
                out.append(
                    f"{key}: initial_probability {ft.initial_probability} is below "
                    f"deletion_threshold {ft.deletion_threshold}: with probability.method static "
                    "every track is deleted as soon as it is made"
                )
            elif ft.tentative_timeout is None:
                out.append(
                    f"{key}: probability.method static never lowers a probability and "
                    "tentative_timeout is null: no track of this type is ever deleted"
                )
            continue
        if ft.initial_probability < ft.deletion_threshold:
            out.append(
                f"{key}: initial_probability {ft.initial_probability} is below "
                f"deletion_threshold {ft.deletion_threshold}: a new track survives only if "
                "its first detection lifts it above the threshold"
            )
        if ft.deletion_threshold == 0.0:
            out.append(
                f"{key}.deletion_threshold = 0: a probability never reaches 0, so no counted "
                f"{name} track is ever deleted (false detections stay forever)"
            )
        if clamp is not None and clamp[0] >= ft.deletion_threshold:
            out.append(
                f"{key}.probability.clamp = {list(clamp)}: the lower clamp is not "
                f"below deletion_threshold {ft.deletion_threshold}, so no counted {name} track "
                "is ever deleted"
            )
    for name, obj in config.object_types.items():
        reachable = [
            ft
            for ft, w in obj.weights.items()
            if w > 0 and config.feature_types[ft].min_features <= MAX_SENSIBLE_MIN_FEATURES
        ]
        if not reachable:
            out.append(
                f"object_types.{name}: none of its positively weighted feature types "
                f"({', '.join(ft for ft, w in obj.weights.items() if w > 0)}) can make a "
                "counted track, so no object is ever classified as it"
            )
    return out


def check_named_files(config: Config) -> None:
    """Check that the files the config names exist (the map; detectors check their own).

    Raises:
        ConfigError: naming the key and the missing file.
    """
    if config.map.file is not None and not Path(config.map.file).is_file():
        raise ConfigError(f"{config.source}: map.file = {config.map.file!r}: no such file")
