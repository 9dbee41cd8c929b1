"""Geometry: fields of view, cameras, transforms, maps and ray casting (thesis 4.1, 4.3, 5.1, 5.2)."""

from .fov import points_in_view

__all__ = ["points_in_view"]
