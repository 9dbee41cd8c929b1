"""Settings that belong to one method of a component that has several.

A face detector is a Haar cascade (``method: haar``, the thesis) or YuNet
(``method: yunet``); ``cascade`` means nothing to YuNet, ``score_threshold``
nothing to the cascade. Such a setting given for the other method is an
error (it would be silently ignored), and an overlay that switches a
detector to another method drops the base's settings of the old method
(:func:`victimfusion.config._merge`), as the tracking strategies do.

This module imports nothing, so the config can use it without importing the
detectors (and OpenCV).
"""

from __future__ import annotations

from collections.abc import Mapping

__all__ = ["DETECTOR_METHODS", "foreign_settings", "method_settings"]

#: Per detector type: its default method and the settings of each method.
DETECTOR_METHODS: Mapping[str, tuple[str, Mapping[str, frozenset[str]]]] = {
    "face": (
        "haar",
        {
            "haar": frozenset({"cascade", "scale_factor", "min_neighbors", "equalize_histogram"}),
            "yunet": frozenset({"score_threshold", "nms_threshold", "yunet_model",
                                "yunet_sha256"}),
        },
    ),
}


def method_settings(detector_type: object, method: object) -> frozenset[str]:
    """The settings that only ``method`` of ``detector_type`` has (empty when none)."""
    entry = DETECTOR_METHODS.get(detector_type) if isinstance(detector_type, str) else None
    if entry is None:
        return frozenset()
    default, methods = entry
    return methods.get(method if method is not None else default, frozenset())


def foreign_settings(detector_type: str, method: str, given: set[str]) -> dict[str, str]:
    """Of the ``given`` settings, those of another method: {setting: its method}."""
    entry = DETECTOR_METHODS.get(detector_type)
    if entry is None:
        return {}
    return {key: other for other, keys in entry[1].items() if other != method
            for key in sorted(given & keys)}
