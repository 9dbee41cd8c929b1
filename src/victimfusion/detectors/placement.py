"""Blob to Feature: a 3D position in ``map`` and a radius in metres (thesis 4.1, 5.2).

Two ways, as the thesis' package ``image_to_world_position`` (5.2):

* :func:`place_with_depth` (``TransformationWithDepth``, 4.1.1): the depth
  at the blob's centre (the median of the valid readings around it) gives the
  point in the optical frame (eq. 4.1, 4.2), the camera pose takes it into
  ``map`` (eq. 4.3).
* :func:`place_with_rays` (``TransformationWithRaycasting``, 4.1.2): the ray
  through the blob's centre (eq. 4.6) is turned into ``map`` (eq. 4.7) and cast
  through the occupancy map; the hit distance places the feature (eq. 4.8).
  All blobs of a frame go to the map in one batched cast (``cast_many``, the
  numba-compiled walk of the 2D grid) when it offers one.
  Without a map, or where the cast fails (unexplored cell, border of the map),
  a configured default distance can be used instead.

The radius is half the blob's larger side, converted to metres at the blob's
distance along the optical axis (similar triangles: metres = pixels · z / f).
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Protocol

import numpy as np

from ..errors import GeometryError
from ..geometry import raycast
from ..geometry.camera import PinholeCamera, robust_depth
from ..geometry.transforms import Transform
from ..messages import Feature
from .blobs import Blob

__all__ = [
    "HIT_KINDS",
    "RayCaster",
    "blob_radius_m",
    "place_along_rays",
    "place_with_depth",
    "place_with_rays",
    "region_depth",
]

#: Kinds of ray hits that place a feature (5.1: the ray hit an obstacle, the
#: floor or the ceiling). Unexplored cells and the map border are failures.
HIT_KINDS = frozenset({"obstacle", "floor", "ceiling", "wall", "occupied", "hit"})


class RayCaster(Protocol):
    """Anything that casts a ray through a map (5.1 ``raycasting`` service).

    ``cast`` returns None when nothing was hit, or an object with ``distance``
    (metres from ``start`` along the unit ``direction``) and optionally
    ``kind`` (a string or an enum whose name is one of :data:`HIT_KINDS`).
    A map that also has ``cast_many(starts, directions, max_range)`` returning
    :class:`~victimfusion.geometry.raycast.RayHits` (the geometry package's
    casters) gets all rays of a frame in one call.
    """

    def cast(self, start: np.ndarray, direction: np.ndarray, max_range: float) -> Any: ...


def blob_radius_m(blob: Blob, camera: PinholeCamera, depth_m: float) -> float:
    """Half the blob's larger side in metres at ``depth_m`` along the optical axis."""
    side = max(blob.width_px / camera.fx, blob.height_px / camera.fy) * depth_m
    return max(0.5 * side, 1e-3)


def region_depth(depth_m: np.ndarray, blob: Blob, fraction: float = 0.5) -> float:
    """The median valid depth in the central ``fraction`` of the blob's box (NaN if none)."""
    half_w = max(0.5 * blob.width_px * fraction, 1.0)
    half_h = max(0.5 * blob.height_px * fraction, 1.0)
    h, w = depth_m.shape
    u0, u1 = max(int(round(blob.u - half_w)), 0), min(int(round(blob.u + half_w)) + 1, w)
    v0, v1 = max(int(round(blob.v - half_h)), 0), min(int(round(blob.v + half_h)) + 1, h)
    patch = depth_m[v0:v1, u0:u1]
    if patch.size == 0:
        return math.nan
    # Subsample big patches: a median of ~2500 readings is as good as of all.
    step = max(1, int(math.sqrt(patch.size / 2500)))
    patch = patch[::step, ::step]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(np.nanmedian(patch))


def place_with_depth(
    blobs: list[Blob],
    camera: PinholeCamera,
    optical_to_map: Transform,
    depth_m: np.ndarray,
    window_px: int = 5,
) -> list[Feature | None]:
    """Features from blobs and a registered depth image (eq. 4.1–4.3, ``TransformationWithDepth``).

    A blob's distance is its own ``depth_m`` if the detector measured one,
    else the median of the valid depths in a ``window_px`` window at its
    centre (:func:`~victimfusion.geometry.camera.robust_depth`), else the
    median over the central half of its box.

    Returns:
        One entry per blob: a Feature, or None where no depth reading exists.
    """
    if not blobs:
        return []
    u = np.array([b.u for b in blobs])
    v = np.array([b.v for b in blobs])
    depth = robust_depth(depth_m, u, v, window=window_px)
    out: list[Feature | None] = []
    for i, blob in enumerate(blobs):
        d = blob.depth_m if blob.depth_m is not None else float(depth[i])
        if not math.isfinite(d):
            d = region_depth(depth_m, blob)
        if not (math.isfinite(d) and d > 0.0):
            out.append(None)
            continue
        point = optical_to_map.apply(camera.pixel_to_point(blob.u, blob.v, d))  # eq. 4.2, 4.3
        out.append(_feature(point, blob, camera, d))
    return out


def _hit_kind_ok(hit: Any) -> bool:
    kind = getattr(hit, "kind", "hit")
    if kind is None:
        return False
    name = getattr(kind, "name", None) or getattr(kind, "value", None) or kind
    return str(name).lower() in HIT_KINDS


def place_with_rays(
    blobs: list[Blob],
    camera: PinholeCamera,
    optical_to_map: Transform,
    raycaster: RayCaster | None,
    max_range_m: float,
    default_distance_m: float | None,
) -> list[Feature | None]:
    """Features from blobs by ray casting (eq. 4.6–4.8, ``TransformationWithRaycasting``).

    Args:
        blobs: Blobs in full-resolution pixels.
        camera: The camera's intrinsics.
        optical_to_map: The optical frame's pose in ``map``.
        raycaster: The occupancy map's ray caster, or None.
        max_range_m: Rays are cast this far.
        default_distance_m: Distance along the ray used without a map, or where
            the cast fails (unexplored cell, map border, nothing hit, a camera
            outside the map's floor..ceiling band); None
            drops such blobs (the thesis' behaviour with a map).

    Returns:
        One entry per blob: a Feature, or None where it could not be placed.
    """
    if not blobs:
        return []
    start = np.asarray(optical_to_map.position, dtype=float)
    rays = camera.pixel_to_ray([b.u for b in blobs], [b.v for b in blobs])  # eq. 4.6
    norms = np.linalg.norm(rays, axis=1)
    directions = optical_to_map.apply_vector(rays / norms[:, None])  # eq. 4.7
    if directions.ndim == 1:
        directions = directions.reshape(1, 3)
    distances = _cast_all(raycaster, start, directions, max_range_m)
    out: list[Feature | None] = []
    for blob, direction, norm, hit in zip(blobs, directions, norms, distances, strict=True):
        distance = hit if hit is not None else default_distance_m
        if distance is None or not (math.isfinite(distance) and distance > 0.0):
            out.append(None)
            continue
        point = start + direction * distance  # eq. 4.8
        z = distance / float(norm)  # distance along the optical axis (the ray has z = 1)
        out.append(_feature(point, blob, camera, z))
    return out


def place_along_rays(
    start: np.ndarray,
    directions: np.ndarray,
    raycaster: RayCaster | None,
    max_range_m: float,
    default_distance_m: float | None,
) -> list[tuple[np.ndarray, float] | None]:
    """Points along rays from ``start`` in ``map`` by ray casting (eq. 4.8), for any sensor.

    The same cast as :func:`place_with_rays` for rays that do not come from a
    pixel (a microphone array's bearing, 7.1): the first obstacle, floor or
    ceiling within ``max_range_m`` places the point; where the cast fails,
    ``default_distance_m`` does (None: no point).

    Returns:
        One entry per ray: (point, distance), or None.
    """
    start = np.asarray(start, dtype=float)
    directions = np.asarray(directions, dtype=float).reshape(-1, 3)
    directions = directions / np.linalg.norm(directions, axis=1)[:, None]
    out: list[tuple[np.ndarray, float] | None] = []
    for direction, hit in zip(
        directions, _cast_all(raycaster, start, directions, max_range_m), strict=True
    ):
        distance = hit if hit is not None else default_distance_m
        if distance is None or not (math.isfinite(distance) and distance > 0.0):
            out.append(None)
            continue
        out.append((start + direction * distance, float(distance)))  # eq. 4.8
    return out


def _cast_all(
    raycaster: RayCaster | None, start: np.ndarray, directions: np.ndarray, max_range_m: float
) -> list[float | None]:
    """The hit distance of each ray, None where it failed (no map, unknown, border, ...).

    A map with ``cast_many`` (the geometry package's casters: one batched,
    numba-compiled walk for all rays of a frame) is asked once; any other
    :class:`RayCaster` once per ray. Both give the same distances.
    """
    n = len(directions)
    if raycaster is None:
        return [None] * n
    cast_many = getattr(raycaster, "cast_many", None)
    if cast_many is not None:
        try:
            hits = cast_many(start, directions, max_range_m)
        except GeometryError:
            return [None] * n  # e.g. a camera above the map's ceiling: every cast fails
        ok = _hits_ok(hits)
        return [float(d) if k else None for d, k in zip(hits.distances, ok, strict=True)]
    out: list[float | None] = []
    for direction in directions:
        try:
            hit = raycaster.cast(start, direction, max_range_m)
        except GeometryError:
            hit = None
        out.append(float(hit.distance) if hit is not None and _hit_kind_ok(hit) else None)
    return out


#: Per code of the geometry package's casters (raycast.HIT_KINDS): does it place?
_CODE_PLACES = np.array([kind in HIT_KINDS for kind in raycast.HIT_KINDS])


def _hits_ok(hits: Any) -> np.ndarray:
    """Whether each of a batch's hits places a feature (its kind is in :data:`HIT_KINDS`)."""
    if isinstance(hits, raycast.RayHits):
        return _CODE_PLACES[np.asarray(hits.codes, dtype=np.intp)]  # no names to compare
    return np.isin(np.asarray(hits.kinds).astype(str), list(HIT_KINDS))


def _feature(point: np.ndarray, blob: Blob, camera: PinholeCamera, depth_m: float) -> Feature:
    """The Feature of a blob placed at ``point``, ``depth_m`` ahead of the camera."""
    return Feature(
        position=tuple(float(c) for c in point),  # type: ignore[arg-type]
        radius=blob_radius_m(blob, camera, depth_m),
        text=blob.text,
    )
