"""Checks of a loaded config: settings that are valid but can never work (``config check``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import ConfigError

if TYPE_CHECKING:
    from ..config import Config

__all__ = ["MAX_SENSIBLE_MIN_FEATURES", "check_named_files", "config_warnings"]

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
