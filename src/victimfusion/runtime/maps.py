"""The map -> ray caster -> occlusion test, once for every door (4.1.2, 4.3, 5.1).

The config's ``map.file`` wins over a map the stream brings (a recording's
``/map``, the bus's ``world/map``); a grid is cast between ``map.floor`` and
``map.ceiling`` (0 and 2.5 m when the config leaves them open).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..config import Config

__all__ = ["MapOcclusion", "caster_for", "occlusion_for"]

#: A grid's extent upwards when the config's map does not say (metres).
DEFAULT_FLOOR = 0.0
DEFAULT_CEILING = 2.5


def caster_for(config: Config, grid: Any) -> Any:
    """The detectors' ray caster: the config's map, else ``grid`` (None: neither)."""
    m = config.map
    if m.file is not None:
        from ..geometry.visibility import load_map

        return load_map(m.file, kind=m.kind, floor=m.floor, ceiling=m.ceiling)
    if grid is None:
        return None
    from ..geometry.raycast import GridRayCaster

    floor = DEFAULT_FLOOR if m.floor is None else m.floor
    ceiling = DEFAULT_CEILING if m.ceiling is None else m.ceiling
    return GridRayCaster(grid, floor=floor, ceiling=ceiling)


def occlusion_of(config: Config, caster: Any) -> Any:
    """The world model's occlusion test through ``caster`` (None: none)."""
    from ..geometry.visibility import OcclusionTest

    return None if caster is None else OcclusionTest(
        caster, unknown_occludes=config.map.unknown_occludes)


def occlusion_for(config: Config, grid: Any) -> Any:
    """The world model's occlusion test through :func:`caster_for` (None: none yet)."""
    return occlusion_of(config, caster_for(config, grid))


class MapOcclusion:
    """The world model's occlusion test through the stream's latest map (4.3, 5.1).

    Before the first map it hides nothing (the field of view alone).
    """

    def __init__(self) -> None:
        self.test: Callable[[Any, np.ndarray], np.ndarray] | None = None

    def __call__(self, sensor: Any, points: np.ndarray) -> np.ndarray:
        if self.test is None:
            return np.ones(len(np.asarray(points).reshape(-1, 3)), dtype=bool)
        return self.test(sensor, points)
