"""The configuration: one YAML file, validated on load.

The built-in default (``defaults/config.yaml``) reproduces the thesis. A
user's file is merged onto it key by key (``null`` removes a default entry,
``inherit: false`` makes the file stand alone). Any problem raises
:class:`~victimfusion.errors.ConfigError` naming the file, the key, the value
and what is accepted.

This module holds the composition (:class:`Config`), loading, the YAML guard,
migration of old keys and the profiles. Each section's schema lives in
:mod:`victimfusion.settings` (feature types, object types and classification,
fusion, messages, sensors and map, bus), and each strategy's parameters beside
the strategy in its registry (:mod:`victimfusion.registry`).
:func:`victimfusion.settings.reference` lists every key as data.
"""

from __future__ import annotations

import copy
import json
import stat
import warnings
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

import yaml
from pydantic import Field, ValidationError, model_validator

from .errors import ConfigError
from .messages import TYPE_NAME_PATTERN
from .method_settings import method_settings
from .settings.bus import BusConfig, Ros2Config
from .settings.classify import AttributeBand, ClassifyConfig, ObjectTypeConfig
from .settings.fusion import (
    FusionConfig,
    FusionCost,
    ObjectPositionMethod,
    ObjectProbabilityMethod,
)
from .settings.messages import MessagesConfig
from .settings.operator import OperatorConfig
from .settings.sensors import (
    AudioSensorConfig,
    CameraConfig,
    Co2SensorConfig,
    MapConfig,
    SensorsConfig,
    Topic,
)
from .settings.tracking import (
    COMPONENT_KEYS,
    DEPRECATED_KEYS,
    AssignmentSettings,
    FeatureTypeConfig,
    MergeConfig,
    PositionSettings,
    ProbabilitySettings,
    migrate_feature_type,
)
from .settings.types import (
    MAX_WEIGHT,
    MIN_WEIGHT,
    Channel,
    Color,
    Flag,
    Integer,
    Number,
    NumberLoader,
    SettingsModel,
    Weight,
    load_yaml,
)
from .validation import describe_validation_error

#: The section schemas, importable from here as before (victimfusion.settings holds them).
__all__ = [
    "COMPONENT_KEYS",
    "DEFAULT_PROFILE",
    "DEPRECATED_KEYS",
    "MAX_SENSIBLE_MIN_FEATURES",
    "MAX_WEIGHT",
    "MIN_WEIGHT",
    "PROFILES",
    "AssignmentSettings",
    "AttributeBand",
    "AudioSensorConfig",
    "BusConfig",
    "CameraConfig",
    "Channel",
    "ClassifyConfig",
    "Co2SensorConfig",
    "Color",
    "Config",
    "ConfigDeprecationWarning",
    "FeatureTypeConfig",
    "Flag",
    "FusionConfig",
    "FusionCost",
    "Integer",
    "MapConfig",
    "MergeConfig",
    "MessagesConfig",
    "Number",
    "ObjectPositionMethod",
    "ObjectProbabilityMethod",
    "ObjectTypeConfig",
    "OperatorConfig",
    "PositionSettings",
    "ProbabilitySettings",
    "Ros2Config",
    "SensorsConfig",
    "Topic",
    "Weight",
    "check_named_files",
    "config_from_mapping",
    "config_warnings",
    "default_config_text",
    "load_config",
    "migrate_feature_type",
    "migrate_mapping",
    "profile_mapping",
]


class ConfigDeprecationWarning(FutureWarning):
    """A config key of an earlier release was read; the message names the new form."""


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


class Config(SettingsModel):
    """The whole configuration of a world model."""

    feature_types: dict[str, FeatureTypeConfig] = Field(
        description="The feature types by name (lower-case snake case): how each is tracked "
        "(4.3) and fused (4.4). Their order is the trackers' order in the object fusion "
        "(Algorithm 2); null in a user file removes a default type.",
    )
    object_types: dict[str, ObjectTypeConfig] = Field(
        description="The object types by name (Table 4.1): what an object can be classified as.",
    )
    profile: str = Field(
        default="default",
        description="The bundled profile this config starts from: default (the improved rules) "
        "or thesis (the thesis' rules, chapter 4).",
    )
    fusion: FusionConfig = Field(
        default=FusionConfig(), description="Object fusion (4.4): how tracks become objects."
    )
    classify: ClassifyConfig = Field(
        default=ClassifyConfig(), description="How objects are classified (4.5)."
    )
    messages: MessagesConfig = Field(
        default=MessagesConfig(),
        description="What the world model accepts of a stream beyond a message's own form.",
    )
    map: MapConfig = Field(
        default=MapConfig(), description="The map the occlusion test casts rays through (4.3)."
    )
    detectors: dict[str, dict[str, Any]] = Field(
        default_factory=dict,
        description="Detector instances by name (4.2, Table 5.1), each with a type (a name of "
        "victimfusion.detectors.base.DETECTORS) and that type's settings; validated by "
        "victimfusion.detectors.",
    )
    sensors: SensorsConfig = Field(
        default=SensorsConfig(),
        description="Topics of a recording that feed the detectors (victimfusion replay).",
    )
    bus: BusConfig = Field(
        default=BusConfig(), description="Where the nodes meet (victimfusion live, node, nodes)."
    )
    operator: OperatorConfig = Field(
        default=OperatorConfig(),
        description="The verification types of the operator's decisions (console, export, "
        "learn).",
    )
    source: str = Field(
        default="<built-in default>", exclude=True,
        description="The file this config was loaded from (for messages; not a key of the file).",
    )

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
        if self.classify.possible_victim_at is not None:
            wanted = {self.classify.possible_victim_type, *self.classify.victim_types}
            missing = sorted(wanted - set(self.object_types))
            if missing:
                raise ValueError(
                    f"classify.possible_victim_at needs the object type(s) {missing} "
                    f"(classify.possible_victim_type / victim_types); known: "
                    f"{sorted(self.object_types)}"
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
    data = load_yaml(default_config_text())
    for overlay in PROFILES[profile]:
        data = _merge(data, load_yaml(default_config_text(overlay)))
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
        loader = NumberLoader(text)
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


# The checks of a loaded config (config check) live in victimfusion.settings.checks.
from .settings.checks import (  # noqa: E402 - they take a Config
    MAX_SENSIBLE_MIN_FEATURES,
    check_named_files,
    config_warnings,
)
