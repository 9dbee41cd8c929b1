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
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import ConfigError
from .messages import TYPE_NAME_PATTERN
from .validation import describe_validation_error

Channel = Annotated[float, Field(ge=0.0, le=1.0)]
Color = tuple[Channel, Channel, Channel]  # RGB in [0, 1]

PositionMethod = Literal["static", "mean", "kalman"]
ProbabilityMethod = Literal["static", "detection_rate", "sensor"]
AssignmentMethod = Literal["greedy", "global"]
ObjectPositionMethod = Literal["sphere", "weighted", "inverse_radius"]
ObjectProbabilityMethod = Literal["mean", "max", "combination"]


class _Config(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class FeatureTypeConfig(_Config):
    """How one feature type is tracked (4.3) and fused (4.4)."""

    new_track_score: float = Field(default=1.5, gt=0.0)
    assignment: AssignmentMethod = "greedy"
    position_method: PositionMethod = "mean"
    kalman_measurement_variance: float = Field(default=0.01, gt=0.0)
    probability_method: ProbabilityMethod = "sensor"
    initial_probability: float = Field(default=0.5, gt=0.0, le=1.0)
    probability_clamp: tuple[float, float] | None = None
    deletion_threshold: float = Field(default=0.1, ge=0.0, lt=1.0)
    min_features: int = Field(default=3, ge=1)
    text_match: bool = False
    shared: bool = False
    max_per_object: int = Field(default=1, ge=1, le=8)
    exclusive: bool = False
    verification: bool = False
    fusion_weight: float = Field(default=1.0, gt=0.0)
    color: Color = (1.0, 1.0, 1.0)

    @model_validator(mode="before")
    @classmethod
    def _verification_defaults(cls, data: Any) -> Any:
        # A verification feature keeps the operator's position, radius and
        # probability 1 and is its own track from the first feature (4.6).
        if isinstance(data, Mapping) and data.get("verification"):
            data = dict(data)
            data.setdefault("position_method", "static")
            data.setdefault("probability_method", "static")
            data.setdefault("initial_probability", 1.0)
            data.setdefault("min_features", 1)
        return data

    @model_validator(mode="after")
    def _consistent(self) -> FeatureTypeConfig:
        if self.probability_clamp is not None:
            lo, hi = self.probability_clamp
            if not 0.0 < lo < hi < 1.0:
                raise ValueError(
                    f"probability_clamp must be [min, max] with 0 < min < max < 1, got [{lo}, {hi}]"
                )
        if self.probability_method == "sensor" and self.initial_probability >= 1.0:
            raise ValueError(
                "initial_probability must be below 1 for probability_method sensor: a track "
                "starting at 1 could never lose probability nor be deleted"
            )
        if self.verification:
            wrong = {
                "position_method": (self.position_method, "static"),
                "probability_method": (self.probability_method, "static"),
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


class ObjectTypeConfig(_Config):
    """One object type and its weight per feature type (Table 4.1)."""

    weights: dict[str, float]
    color: Color = (1.0, 1.0, 1.0)

    @model_validator(mode="after")
    def _has_positive_weight(self) -> ObjectTypeConfig:
        if not any(w > 0 for w in self.weights.values()):
            raise ValueError(
                "an object type needs at least one positive weight (eq. 4.30 divides by "
                f"their sum), got {dict(self.weights)}"
            )
        return self


class FusionConfig(_Config):
    """Object fusion (4.4) and the object's position and probability (4.4.1, 4.4.2)."""

    penalty_no_feature: float = Field(default=0.5, ge=0.0)
    penalty_new_object: float = Field(default=1.0, ge=0.0)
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


class SensorsConfig(_Config):
    """Which topics of a recording feed the detectors (``victimfusion replay``, 5.3, 5.4).

    ``cameras`` maps a camera's name (written to ``FeatureBatch.sensor.frame``)
    to its topics. A frame's camera pose is looked up in tf at the image stamp
    (``map_frame`` -> the camera frame); a frame whose transform is not known
    yet waits up to ``tf_wait_s`` of stream time and is then dropped and
    counted, never extrapolated.
    """

    cameras: dict[str, CameraConfig | None] = Field(default_factory=dict)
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


class Config(_Config):
    """The whole configuration of a world model."""

    feature_types: dict[str, FeatureTypeConfig]
    object_types: dict[str, ObjectTypeConfig]
    fusion: FusionConfig = FusionConfig()
    map: MapConfig = MapConfig()
    # Detector instances by name (4.2, Table 5.1); validated by victimfusion.detectors.
    detectors: dict[str, dict[str, Any]] = Field(default_factory=dict)
    # Topics of a recording -> the detectors' inputs (victimfusion replay).
    sensors: SensorsConfig = SensorsConfig()
    # Where the nodes meet (victimfusion live, node, nodes).
    bus: BusConfig = BusConfig()
    source: str = Field(default="<built-in default>", exclude=True)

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
            if ft is not None and ft not in self.feature_types:
                raise ValueError(
                    f"detectors.{name}.feature_type = {ft!r}: not a feature type of this config; "
                    f"known: {', '.join(self.feature_types)} (add it under feature_types)"
                )
        for name, obj in self.object_types.items():
            unknown = sorted(set(obj.weights) - set(self.feature_types))
            if unknown:
                raise ValueError(
                    f"object_types.{name}.weights: unknown feature type(s) {unknown}; "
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


def default_config_text() -> str:
    """The text of the built-in default config file."""
    return resources.files("victimfusion").joinpath("defaults/config.yaml").read_text("utf-8")


def _merge(base: Any, override: Any) -> Any:
    """Merge ``override`` onto ``base``: mappings key by key, ``None`` deletes."""
    if isinstance(base, dict) and isinstance(override, dict):
        out = copy.deepcopy(base)
        for key, value in override.items():
            if value is None:
                out.pop(key, None)
            elif key in out:
                out[key] = _merge(out[key], value)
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


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text("utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: config file not found") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read config file: {exc.strerror}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(f"{path}: invalid YAML{where}: {problem}") from None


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
    user_detectors = user.get("detectors")
    user_detectors = user_detectors if isinstance(user_detectors, dict) else {}
    detectors = merged.get("detectors")
    if isinstance(detectors, dict):
        for name in list(detectors):
            det = detectors[name]
            ft = det.get("feature_type", det.get("type")) if isinstance(det, dict) else None
            if ft in removed and name not in user_detectors:
                del detectors[name]


def load_config(path: str | Path | None = None) -> Config:
    """Load the config: the built-in default, or ``path`` merged onto it.

    Args:
        path: a YAML file, or None for the built-in default.

    Raises:
        ConfigError: the file is missing, unreadable, not YAML, or invalid.
    """
    default = yaml.safe_load(default_config_text())
    if path is None:
        return config_from_mapping(default, "<built-in default>")
    path = Path(path)
    user = _read_yaml(path)
    if user is None:
        user = {}
    if not isinstance(user, dict):
        raise ConfigError(f"{path}: the config must be a YAML mapping, got {type(user).__name__}")
    inherit = user.pop("inherit", True)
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
