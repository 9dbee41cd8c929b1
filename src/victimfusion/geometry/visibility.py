"""Visibility with occlusion: the ray-casting visibility test of thesis 4.3 and 5.1.

"The simple visibility test for cameras checks, if the feature tracks are
inside the view frustum of the camera. A more complex visibility test uses
ray casting similar to 4.1.2. This prevents the deletion of feature tracks
hidden behind a wall." (4.3). :func:`visible_points` is that complex test:
the field of view of :func:`~victimfusion.geometry.fov.points_in_view`
combined with an :class:`OcclusionTest` over any
:class:`~victimfusion.geometry.raycast.RayCaster` (2D grid or 3D OctoMap).

Unexplored space does not occlude by default: the map does not know it is
solid, and treating it as a wall would keep tracks in unexplored areas from
ever losing probability. Rays that leave the map do not occlude either.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..errors import GeometryError
from ..messages import SensorView
from .fov import points_in_view
from .grid import OccupancyGrid
from .raycast import GridRayCaster, RayCaster

__all__ = ["OcclusionTest", "load_map", "visible_points"]


class OcclusionTest:
    """Which points the map does not hide from a sensor (the ``is_visible`` service, 5.1).

    Callable as ``occlusion(sensor, points) -> bool mask``: True where a ray
    from ``sensor.position`` reaches the point.

    Args:
        caster: The map to cast rays through.
        tolerance: The last ``tolerance`` metres before each point are not
            tested, so a feature lying on a wall surface (where 4.1.2 puts
            it) counts as visible; default: the map's resolution.
        unknown_occludes: Treat unexplored space as solid (default False).
    """

    def __init__(
        self, caster: RayCaster, tolerance: float | None = None, unknown_occludes: bool = False
    ) -> None:
        if tolerance is not None and not (math.isfinite(tolerance) and tolerance >= 0.0):
            raise GeometryError(f"tolerance must be finite and >= 0, got {tolerance!r}")
        self.caster = caster
        self.tolerance = tolerance
        self.unknown_occludes = bool(unknown_occludes)

    def __call__(self, sensor: SensorView, points: np.ndarray) -> np.ndarray:
        """A boolean mask over ``points`` (n, 3) in ``map``: True = not hidden by the map."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        if len(pts) == 0:
            return np.zeros(0, dtype=bool)
        return self.caster.visible_many(
            np.asarray(sensor.position, dtype=float), pts, self.tolerance, self.unknown_occludes
        )


def visible_points(
    sensor: SensorView,
    points: np.ndarray,
    occlusion: Callable[[SensorView, np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """The visibility test of 4.3: inside the field of view and, if given, not occluded.

    Args:
        sensor: The sensor's pose and field of view.
        points: (n, 3) points in ``map`` (e.g. feature-track positions).
        occlusion: An :class:`OcclusionTest` (or any callable with its
            signature); None for the field of view alone.

    Returns:
        An (n,) boolean mask. Rays are cast only for points inside the view.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    mask = points_in_view(sensor, pts)
    if occlusion is not None and mask.any():
        idx = np.flatnonzero(mask)
        mask[idx] = np.asarray(occlusion(sensor, pts[idx]), dtype=bool)
    return mask


def load_map(
    path: str | Path,
    kind: str = "grid",
    floor: float | None = None,
    ceiling: float | None = None,
    max_range: float = math.inf,
) -> RayCaster:
    """Load a map for ray casting and occlusion.

    Args:
        path: ``kind="grid"``: a ROS ``map_server`` YAML (with its image);
            ``kind="octomap"``: a binary OctoMap ``.bt`` file.
        kind: ``grid`` (2D, thesis 4.1.2) or ``octomap`` (3D, thesis 7.1).
        floor: Floor plane height in metres; default 0.0 for a grid, none
            for an OctoMap.
        ceiling: Ceiling plane height in metres; default 2.5 for a grid,
            none for an OctoMap.
        max_range: Default ray length in metres.

    Raises:
        GeometryError: Naming the file and key for a bad map, the accepted
            kinds for a bad ``kind``, or ``pip install victimfusion[map3d]``
            when an OctoMap is asked for without octomap-python.
    """
    if kind == "grid":
        return GridRayCaster(
            OccupancyGrid.load(path),
            floor=0.0 if floor is None else floor,
            ceiling=2.5 if ceiling is None else ceiling,
            max_range=max_range,
        )
    if kind == "octomap":
        from .octomap3d import OctoMapRayCaster

        return OctoMapRayCaster.from_file(
            path,
            floor=-math.inf if floor is None else floor,
            ceiling=math.inf if ceiling is None else ceiling,
            max_range=max_range,
        )
    raise GeometryError(f"map kind {kind!r} is not known; accepted: grid, octomap")
