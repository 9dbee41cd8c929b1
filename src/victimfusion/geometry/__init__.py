"""Geometry: fields of view, cameras, transforms, maps and ray casting.

Thesis 4.1 (depth projection, ray casting), 4.3 (visibility), 5.1
(``raycasting_map``), 5.2 (``image_to_world_position``) and 7.1 (3D map).
The OctoMap caster lives in :mod:`victimfusion.geometry.octomap3d` and needs
``pip install victimfusion[map3d]``; it is not imported here.
"""

from .camera import PinholeCamera, depth_to_metres, robust_depth
from .fov import points_in_view
from .grid import OccupancyGrid
from .raycast import GridRayCaster, RayCaster, RayHit, RayHits
from .thermal import celsius_to_raw, raw_to_celsius
from .transforms import (
    BODY_TO_OPTICAL,
    OPTICAL_TO_BODY,
    Transform,
    TransformBuffer,
    body_to_optical,
    optical_to_body,
)
from .visibility import OcclusionTest, load_map, visible_points

__all__ = [
    "BODY_TO_OPTICAL",
    "OPTICAL_TO_BODY",
    "GridRayCaster",
    "OccupancyGrid",
    "OcclusionTest",
    "PinholeCamera",
    "RayCaster",
    "RayHit",
    "RayHits",
    "Transform",
    "TransformBuffer",
    "body_to_optical",
    "celsius_to_raw",
    "depth_to_metres",
    "load_map",
    "optical_to_body",
    "points_in_view",
    "raw_to_celsius",
    "robust_depth",
    "visible_points",
]
