"""Helpers for the tests: build FeatureBatch messages the way a detector would."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any, TypeVar

from victimfusion import load_config
from victimfusion.config import Config

T = TypeVar("T")


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free now (for a process the test starts)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_until(predicate: Callable[[], T], timeout: float = 60.0, what: str = "the condition",
               every: float = 0.05) -> T:
    """``predicate()``'s first true value within ``timeout`` seconds (polled every ``every``).

    Raises:
        AssertionError: it never came.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(every)
    raise AssertionError(f"timed out waiting for {what}")

FRUSTUM = {
    "kind": "frustum",
    "h_fov_deg": 58.0,
    "v_fov_deg": 45.0,
    "min_range": 0.3,
    "max_range": 6.0,
}


def batch(
    stamp: float,
    feature_type: str,
    features: list[tuple[Any, ...]],
    *,
    sensor_position: tuple[float, float, float] = (0.0, 0.0, 0.3),
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0),
    fov: dict | None = FRUSTUM,
    p_seen: float = 0.7,
    p_unseen: float = 0.4,
) -> dict:
    """A FeatureBatch dict; each feature is (position, radius) or (position, radius, text)."""
    feats = []
    for f in features:
        item = {"position": list(f[0]), "radius": f[1]}
        if len(f) > 2:
            item["text"] = f[2]
        feats.append(item)
    sensor: dict[str, Any] = {
        "frame": "kinect",
        "position": list(sensor_position),
        "orientation": list(orientation),
        "fov": fov,  # None: the explicit "no field of view"
    }
    return {
        "stamp": stamp,
        "detector": f"test_{feature_type}",
        "feature_type": feature_type,
        "sensor": sensor,
        "p_seen": p_seen,
        "p_unseen": p_unseen,
        "features": feats,
    }


def config_with(**feature_overrides: dict) -> Config:
    """The default config with some feature-type settings changed."""
    base = load_config()
    data = base.model_dump(mode="json")
    for name, changes in feature_overrides.items():
        data["feature_types"][name].update(changes)
    from victimfusion.config import config_from_mapping

    return config_from_mapping(data, "<test>")
