"""Ray casting and visibility over a 3D OctoMap (thesis 7.1, the planned ``raycasting_octomap``).

The thesis's 2D grid "does not contain information about the height of
obstacles": a heat source seen through a hole in a wall is placed on the
wall (Figure 4.5(a), observed in the evaluation, Section 6). Its Future Work
(7.1) proposes a node that "would provide the same service as the existing
ROS node raycasting_map and internally use the 3d Octomap [HWB+13]". This
is that node as a library: :class:`OctoMapRayCaster` implements
:class:`~victimfusion.geometry.raycast.RayCaster` exactly as the 2D
:class:`~victimfusion.geometry.raycast.GridRayCaster` does, so the user
picks a map and nothing else changes.

The map is an ``octomap.OcTree`` from the ``octomap-python`` package
(``pip install victimfusion[map3d]``), imported lazily so the rest of
victimfusion works without it. It is filled from depth images (through a
:class:`~victimfusion.geometry.camera.PinholeCamera` and the camera's pose)
or point clouds, or read from a ``.bt`` file (``octomap_server``'s
``octomap_saver``).

Hit kinds are those of the 2D caster. A hit point lies where the ray enters
the hit voxel (eq. 4.8 with that distance), not at the voxel centre.
``border`` means the ray left the bounding box of the known map. Optional
floor and ceiling planes work as in 4.1.2 (off by default: a 3D map usually
holds the floor).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import GeometryError
from .camera import PinholeCamera
from .raycast import (
    _BORDER,
    _MAX_RANGE,
    _OBSTACLE,
    _UNKNOWN,
    RayCaster,
    RayHits,
    prepare_rays,
)
from .transforms import OPTICAL_TO_BODY, Transform

__all__ = ["OctoMapRayCaster", "import_octomap"]

_INSTALL_HINT = "the 3D map needs octomap-python: pip install victimfusion[map3d]"


def import_octomap() -> Any:
    """Import the ``octomap`` module of ``octomap-python``.

    Raises:
        GeometryError: Saying ``pip install victimfusion[map3d]`` when it is missing.
    """
    try:
        import octomap
    except ImportError as exc:
        raise GeometryError(f"{_INSTALL_HINT} ({exc})") from exc
    return octomap


def _box_interval(start, d, lo, hi) -> tuple[float, float]:
    """Entry and exit distances of a ray through an axis-aligned box (slab method).

    Plain floats: this runs once or twice per ray, where numpy's call
    overhead would dominate.
    """
    near, far = -math.inf, math.inf
    for k in range(3):
        s, dk, a, b = float(start[k]), float(d[k]), float(lo[k]), float(hi[k])
        if dk == 0.0:
            if s < a or s > b:  # parallel to this slab and outside it
                return math.inf, -math.inf
            continue
        t0, t1 = (a - s) / dk, (b - s) / dk
        if t0 > t1:
            t0, t1 = t1, t0
        near, far = max(near, t0), min(far, t1)
    return near, far


class OctoMapRayCaster(RayCaster):
    """The ``raycasting`` and ``is_visible`` services over a 3D OctoMap (thesis 7.1).

    Args:
        tree: An ``octomap.OcTree``; default: a new empty one.
        resolution: Voxel size in metres for a new tree.
        floor: Optional floor plane height in ``map`` (−inf: none).
        ceiling: Optional ceiling plane height (+inf: none).
        max_range: Default ray length in metres.

    Raises:
        GeometryError: When ``octomap-python`` is not installed, or
            ``floor >= ceiling``.
    """

    def __init__(
        self,
        tree: Any = None,
        resolution: float = 0.05,
        floor: float = -math.inf,
        ceiling: float = math.inf,
        max_range: float = math.inf,
    ) -> None:
        self._octomap = import_octomap()
        if tree is None:
            if not (math.isfinite(resolution) and resolution > 0.0):
                raise GeometryError(f"octomap resolution must be > 0, got {resolution!r}")
            tree = self._octomap.OcTree(float(resolution))
        if not floor < ceiling:
            raise GeometryError(f"need floor < ceiling, got floor={floor!r}, ceiling={ceiling!r}")
        if not max_range > 0.0:
            raise GeometryError(f"max_range must be > 0, got {max_range!r}")
        self.tree = tree
        self.floor, self.ceiling, self.max_range = float(floor), float(ceiling), float(max_range)

    # -- files --------------------------------------------------------------

    @classmethod
    def from_file(cls, path: str | Path, **kwargs: float) -> OctoMapRayCaster:
        """Read a binary OctoMap (``.bt``, as ``octomap_saver`` writes it).

        Args:
            path: The ``.bt`` file.
            **kwargs: ``floor``, ``ceiling``, ``max_range`` as in the constructor.

        Raises:
            GeometryError: Naming the file when it is missing or not an OctoMap.
        """
        octomap = import_octomap()
        path = Path(path)
        if not path.is_file():
            raise GeometryError(f"{path}: OctoMap file does not exist")
        tree = octomap.OcTree(0.1)
        if not tree.readBinary(str(path).encode()):
            raise GeometryError(f"{path}: not a binary OctoMap (.bt) file octomap can read")
        return cls(tree, **kwargs)

    def save(self, path: str | Path) -> None:
        """Write the map as a binary OctoMap (``.bt``)."""
        if not self.tree.writeBinary(str(path).encode()):
            raise GeometryError(f"{path}: octomap could not write the file")

    # -- filling ------------------------------------------------------------

    def insert_point_cloud(
        self, points: object, origin: object, max_range: float | None = None
    ) -> None:
        """Integrate a point cloud in ``map`` measured from ``origin`` (``insertPointCloud``).

        Space along each beam becomes free, its end point occupied.

        Args:
            points: (n, 3) measured end points in ``map``; NaN rows are skipped.
            origin: (3,) sensor position in ``map``.
            max_range: Beams are inserted up to this length (metres); default: whole beams.
        """
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        pts = np.ascontiguousarray(pts[np.isfinite(pts).all(axis=1)])
        o = np.asarray(origin, dtype=np.float64).reshape(-1)
        if o.shape != (3,) or not np.isfinite(o).all():
            raise GeometryError(f"point cloud origin must be 3 finite numbers, got {origin!r}")
        if len(pts):
            self.tree.insertPointCloud(pts, o, -1.0 if max_range is None else float(max_range))

    def insert_depth_image(
        self,
        camera: PinholeCamera,
        depth_m: np.ndarray,
        pose: Transform,
        stride: int = 1,
        max_range: float | None = None,
    ) -> int:
        """Integrate a depth image (eq. 4.1–4.3 for every valid pixel).

        Args:
            camera: The depth camera's intrinsics.
            depth_m: (height, width) metres, NaN for no reading (see
                :func:`~victimfusion.geometry.camera.depth_to_metres`).
            pose: The camera's *body-frame* pose in ``map`` (REP-103, x
                forward, as a ``SensorView``); the optical rotation is applied here.
            stride: Use every ``stride``-th pixel in each direction.
            max_range: As in :meth:`insert_point_cloud`.

        Returns:
            The number of points inserted.
        """
        depth = np.asarray(depth_m, dtype=float)
        if depth.shape != (camera.height, camera.width):
            raise GeometryError(
                f"depth image shape {depth.shape} does not match camera "
                f"{camera.name!r} ({camera.height}, {camera.width})"
            )
        if not (isinstance(stride, int) and stride >= 1):
            raise GeometryError(f"stride must be a positive integer, got {stride!r}")
        v, u = np.mgrid[0 : camera.height : stride, 0 : camera.width : stride]
        d = depth[v, u]
        valid = np.isfinite(d) & (d > 0.0)
        points_optical = camera.pixel_to_point(u[valid], v[valid], d[valid])  # eq. 4.2
        points = pose.compose(OPTICAL_TO_BODY).apply(points_optical.reshape(-1, 3))  # eq. 4.3
        self.insert_point_cloud(points, pose.position, max_range)
        return len(points)

    # -- queries ------------------------------------------------------------

    @property
    def resolution(self) -> float:
        return float(self.tree.getResolution())

    def _known(self, point: np.ndarray) -> bool:
        node = self.tree.search(point)
        try:
            node.getOccupancy()
        except self._octomap.NullPointerException:
            return False
        return True

    def _voxel(self, centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        half = self.resolution / 2.0
        return centre - half, centre + half

    def _bounds(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The metric bounding box of the known map; None for an empty map."""
        if self.tree.size() == 0:
            return None
        return (
            np.asarray(self.tree.getMetricMin(), dtype=float),
            np.asarray(self.tree.getMetricMax(), dtype=float),
        )

    def _walk(
        self,
        start: np.ndarray,
        d: np.ndarray,
        limit: float,
        limit_code: int,
        ignore_unknown: bool,
        bounds: tuple[np.ndarray, np.ndarray] | None,
    ) -> tuple[float, int]:
        """Distance and kind code where one ray ends (``OcTree.castRay`` does the walking).

        Outside the box of known voxels everything is unexplored: a ray that
        starts there ends at once (``border``, as leaving the map), unless
        unknown space lets it pass (visibility), in which case it is walked from
        where it enters the box, or reaches its limit when it never does.
        """
        if bounds is None:  # an empty map: nothing known anywhere
            return (limit, limit_code) if ignore_unknown else (0.0, _UNKNOWN)
        lo, hi = bounds
        if (start < lo).any() or (start > hi).any():
            if not ignore_unknown:
                return 0.0, _BORDER
            near, far = _box_interval(start, d, lo, hi)
            if near > far or far <= 0.0 or near >= limit:
                return limit, limit_code  # never enters the known box
            entry = max(near, 0.0)
            inside = np.clip(start + d * entry, lo, hi)
            dist, code = self._walk(inside, d, limit - entry, limit_code, True, bounds)
            return entry + dist, code
        _, t_box = _box_interval(start, d, lo, hi)
        length = min(limit, t_box)
        offset = 0.0
        origin = start
        end = np.zeros(3)
        for _ in range(2):
            hit = self.tree.castRay(
                origin,
                d,
                end,
                ignoreUnknownCells=ignore_unknown,
                maxRange=max(length - offset, 1e-9),
            )
            vlo, vhi = self._voxel(end)
            entry, leave = _box_interval(origin, d, vlo, vhi)
            if hit and entry <= 0.0 <= leave and offset == 0.0:
                # The start's own voxel is not tested (as in the 2D grid): skip past it.
                offset = leave + 1e-9
                origin = start + d * offset
                continue
            break
        distance = offset + max(entry, 0.0)
        if hit:
            return min(distance, length), _OBSTACLE
        # castRay tests the range against voxel centres before it looks the
        # voxel up, so a stop inside the range is an unknown voxel.
        inside_range = float(np.linalg.norm(end - origin)) <= length - offset
        if not ignore_unknown and inside_range and not self._known(end):
            return min(distance, length), _UNKNOWN
        return length, (limit_code if limit <= t_box else _BORDER)

    def cast_many(self, starts: object, directions: object, max_range: object = None) -> RayHits:
        """Cast many rays (one ``OcTree.castRay`` call per ray).

        Raises:
            GeometryError: For NaN, a zero-length direction, or a start
                outside the floor..ceiling band.
        """
        default = self.max_range if max_range is None else max_range
        s, d, r = prepare_rays(starts, directions, default)
        self._check_heights(s)
        limit, limit_code = self._limits(s, d, r)
        dist = np.empty(len(s))
        codes = np.empty(len(s), dtype=np.int8)
        bounds = self._bounds()
        for i in range(len(s)):
            dist[i], codes[i] = self._walk(
                s[i], d[i], float(limit[i]), int(limit_code[i]), False, bounds
            )
        return RayHits(s + d * dist[:, None], dist, codes)  # eq. 4.8

    def _reaches(self, observer, targets, tolerance, unknown_occludes):
        o = observer[None, :]
        self._check_heights(o)
        offset = targets - observer
        length = np.linalg.norm(offset, axis=1)
        dirs = offset / length[:, None]
        starts = np.broadcast_to(o, targets.shape)
        # the tolerance applies vertically too (as in the 2D grid)
        limit, limit_code = self._limits(
            starts, dirs, length - tolerance, self.floor - tolerance, self.ceiling + tolerance
        )
        out = np.empty(len(targets), dtype=bool)
        bounds = self._bounds()
        if unknown_occludes and (
            bounds is None or (observer < bounds[0]).any() or (observer > bounds[1]).any()
        ):
            out[:] = False  # the observer stands in unexplored space, which hides
            return out
        for i in range(len(targets)):
            _, code = self._walk(
                observer, dirs[i], float(limit[i]), int(limit_code[i]), not unknown_occludes, bounds
            )
            out[i] = code in (_MAX_RANGE, _BORDER)
        return out
