"""Ray casting through a 2D occupancy grid (thesis 4.1.2, Figure 4.4(b); Section 5.1).

This is the ``raycasting`` and ``is_visible`` services of the thesis's ROS
node ``raycasting_map`` as a library. A 3D ray (start, direction) in the
``map`` frame is projected onto the grid and walked cell by cell with the
exact grid traversal of Amanatides and Woo (1987), which visits every cell
the ray crosses (the thesis uses Bresenham's line algorithm [Bre65], which
can step diagonally past a corner). While walking, the ray's height is
tested against the user-defined floor and ceiling planes: "Without the floor
plane objects lying on the floor are projected onto the next obstacle behind
them. Without the ceiling plane objects above it and behind an obstacle are
projected onto the obstacles." The ray ends at the first of:

* ``obstacle``: it enters a cell with occupancy ≥ ``occupied_threshold``;
* ``floor`` / ``ceiling``: its height reaches the floor / ceiling plane;
* ``unknown``: it enters an unexplored cell (−1);
* ``border``: it leaves the map;
* ``max_range``: it has travelled ``max_range`` metres.

The hit point is eq. 4.8: ``position = start + dir · distance`` with a unit
``dir``, so ``distance`` is in metres. The cell that holds the start is not
tested (the sensor is there, so it is not solid), and a start outside the
map is a ``border`` hit at distance 0.

:class:`RayCaster` is the interface every map implements (this 2D grid and
the 3D :class:`~victimfusion.geometry.octomap3d.OctoMapRayCaster`, thesis
7.1): pick one, and nothing else changes.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from ..errors import GeometryError
from .grid import OccupancyGrid

__all__ = [
    "BORDER",
    "CEILING",
    "FLOOR",
    "HIT_KINDS",
    "MAX_RANGE",
    "OBSTACLE",
    "UNKNOWN",
    "GridRayCaster",
    "RayCaster",
    "RayHit",
    "RayHits",
    "prepare_rays",
]

#: The kinds of intersection of the ``raycasting`` service (Section 5.1).
OBSTACLE, FLOOR, CEILING, UNKNOWN, BORDER, MAX_RANGE = (
    "obstacle",
    "floor",
    "ceiling",
    "unknown",
    "border",
    "max_range",
)
#: All kinds, indexed by the integer codes used in :class:`RayHits`.
HIT_KINDS: tuple[str, ...] = (OBSTACLE, FLOOR, CEILING, UNKNOWN, BORDER, MAX_RANGE)
_OBSTACLE, _FLOOR, _CEILING, _UNKNOWN, _BORDER, _MAX_RANGE = range(6)

# Cell codes of the grid as the traversal sees it.
_CELL_FREE, _CELL_OBSTACLE, _CELL_UNKNOWN = 0, 1, 2


@dataclass(frozen=True)
class RayHit:
    """Where one ray ended (the reply of the ``raycasting`` service).

    Attributes:
        point: The hit position in ``map`` (eq. 4.8), shape (3,).
        distance: Metres from the start along the ray.
        kind: One of ``obstacle``, ``floor``, ``ceiling``, ``unknown``,
            ``border``, ``max_range``.
    """

    point: np.ndarray
    distance: float
    kind: str

    @property
    def is_surface(self) -> bool:
        """Whether the ray hit something solid (obstacle, floor or ceiling).

        Only then is ``point`` a usable feature position (4.1.2: the ray
        casting "can fail" on unknown cells and the border of the map).
        """
        return self.kind in (OBSTACLE, FLOOR, CEILING)


@dataclass(frozen=True)
class RayHits:
    """Where many rays ended: the batch form of :class:`RayHit`.

    Attributes:
        points: (n, 3) hit positions (eq. 4.8).
        distances: (n,) metres along each ray.
        codes: (n,) int8 indices into :data:`HIT_KINDS`.
    """

    points: np.ndarray
    distances: np.ndarray
    codes: np.ndarray

    @property
    def kinds(self) -> np.ndarray:
        """(n,) kind names."""
        return np.asarray(HIT_KINDS, dtype=object)[self.codes]

    def __len__(self) -> int:
        return len(self.distances)

    def __getitem__(self, i: int) -> RayHit:
        return RayHit(self.points[i].copy(), float(self.distances[i]), HIT_KINDS[self.codes[i]])


def _as_rows(value: object, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape == (3,):
        arr = arr.reshape(1, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise GeometryError(f"{name} must have shape (n, 3) or (3,), got {arr.shape}")
    return arr


def prepare_rays(
    starts: object, directions: object, max_range: object
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate and broadcast rays: starts (n, 3), unit directions (n, 3), max ranges (n,).

    Raises:
        GeometryError: For NaN or infinite values, a zero-length direction or
            a max range that is not > 0, naming the ray and the value.
    """
    s = _as_rows(starts, "ray start")
    d = _as_rows(directions, "ray direction")
    if s.shape != d.shape:
        try:
            s, d = np.broadcast_arrays(s, d)
        except ValueError as exc:
            raise GeometryError(
                f"{len(s)} ray starts do not match {len(d)} ray directions") from exc
    for arr, name in ((s, "ray start"), (d, "ray direction")):
        if not np.isfinite(arr).all():  # one test for all; the offender is named below
            bad = ~np.isfinite(arr).all(axis=1)
            i = int(np.argmax(bad))
            raise GeometryError(f"{name} {i} must be finite, got {arr[i].tolist()!r}")
    norm = np.linalg.norm(d, axis=1)
    if norm.min() < 1e-12:
        i = int(np.argmax(norm < 1e-12))
        raise GeometryError(f"ray direction {i} has zero length: {d[i].tolist()!r}")
    r = np.broadcast_to(np.asarray(max_range, dtype=float), (len(s),))
    if np.isnan(r).any() or (r <= 0.0).any():
        i = int(np.argmax(np.isnan(r) | (r <= 0.0)))
        raise GeometryError(f"max_range of ray {i} must be > 0, got {r[i]!r}")
    return np.array(s), d / norm[:, None], np.array(r)


def _targets(observer: object, targets: object) -> tuple[np.ndarray, np.ndarray]:
    o = np.asarray(observer, dtype=float)
    if o.shape != (3,) or not np.isfinite(o).all():
        raise GeometryError(f"observer must be 3 finite numbers, got {observer!r}")
    t = _as_rows(targets, "target")
    bad = ~np.isfinite(t).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise GeometryError(f"target {i} must be finite, got {t[i].tolist()!r}")
    return o, t


class RayCaster(ABC):
    """The ray-casting interface shared by the 2D grid and the 3D map (thesis 5.1, 7.1).

    Attributes:
        floor: Height of the floor plane in ``map`` (metres); −inf for none.
        ceiling: Height of the ceiling plane; +inf for none.
        max_range: Default length of a ray in metres.
    """

    floor: float
    ceiling: float
    max_range: float

    @property
    @abstractmethod
    def resolution(self) -> float:
        """Cell (voxel) edge length in metres; the default visibility tolerance."""

    @abstractmethod
    def cast_many(self, starts: object, directions: object, max_range: object = None) -> RayHits:
        """Cast many rays (the ``raycasting`` service in batch).

        Args:
            starts: (n, 3) ray starts in ``map``, or one (3,) start for all rays.
            directions: (n, 3) directions (any non-zero length), or one (3,).
            max_range: Metres, a scalar or (n,); default :attr:`max_range`.
        """

    @abstractmethod
    def _reaches(
        self, observer: np.ndarray, targets: np.ndarray, tolerance: float, unknown_occludes: bool
    ) -> np.ndarray:
        """Whether a ray from ``observer`` reaches each target (distances > tolerance)."""

    def cast(self, start: object, direction: object, max_range: float | None = None) -> RayHit:
        """Cast one ray (the ``raycasting`` service): where does it end, and on what?"""
        return self.cast_many(start, direction, max_range)[0]

    def _limits(
        self,
        starts: np.ndarray,
        dirs: np.ndarray,
        max_range: np.ndarray,
        floor: np.ndarray | float | None = None,
        ceiling: np.ndarray | float | None = None,
    ):
        """Distance to the first of floor, ceiling and max range, and which it is.

        ``floor``/``ceiling`` (per ray) replace the caster's planes, e.g. to let a
        visibility ray reach a target that lies just below the floor plane.
        """
        floor = self.floor if floor is None else floor
        ceiling = self.ceiling if ceiling is None else ceiling
        z, dz = starts[:, 2], dirs[:, 2]
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            t_floor = np.where(dz < 0.0, (floor - z) / dz, np.inf)
            t_ceiling = np.where(dz > 0.0, (ceiling - z) / dz, np.inf)
        limit = np.minimum(max_range, np.minimum(t_floor, t_ceiling))
        code = np.full(len(z), _MAX_RANGE, dtype=np.int8)
        code[t_ceiling <= max_range] = _CEILING
        code[(t_floor <= max_range) & (t_floor <= t_ceiling)] = _FLOOR
        return np.maximum(limit, 0.0), code

    def _check_heights(self, starts: np.ndarray) -> None:
        bad = (starts[:, 2] < self.floor) | (starts[:, 2] > self.ceiling)
        if bad.any():
            i = int(np.argmax(bad))
            raise GeometryError(
                f"ray start {i} at height z={float(starts[i, 2])!r} is outside the floor..ceiling "
                f"band [{self.floor!r}, {self.ceiling!r}]"
            )

    def visible_many(
        self,
        observer: object,
        targets: object,
        tolerance: float | None = None,
        unknown_occludes: bool = False,
    ) -> np.ndarray:
        """Whether the map lets ``observer`` see each target (the ``is_visible`` service).

        A target is visible when a ray from the observer reaches it without
        hitting an obstacle, the floor or the ceiling. Unexplored cells do
        *not* occlude unless ``unknown_occludes`` (the map does not know
        they are solid, and calling them walls would stop tracks from ever
        losing probability); leaving the map does not occlude either.

        Args:
            observer: The sensor position (3,) in ``map``.
            targets: (n, 3) or (3,) points in ``map``.
            tolerance: The last ``tolerance`` metres before a target are not
                tested, so a point on (or just inside) a wall surface counts
                as visible; default: the map's :attr:`resolution`.
            unknown_occludes: Treat unexplored space as solid.

        Returns:
            An (n,) boolean array.
        """
        o, t = _targets(observer, targets)
        tol = self.resolution if tolerance is None else float(tolerance)
        if not (math.isfinite(tol) and tol >= 0.0):
            raise GeometryError(f"tolerance must be finite and >= 0, got {tolerance!r}")
        visible = np.ones(len(t), dtype=bool)
        far = np.linalg.norm(t - o, axis=1) > tol
        if far.any():
            visible[far] = self._reaches(o, t[far], tol, bool(unknown_occludes))
        return visible

    def is_visible(
        self,
        observer: object,
        target: object,
        tolerance: float | None = None,
        unknown_occludes: bool = False,
    ) -> bool:
        """Whether ``observer`` can see ``target`` (see :meth:`visible_many`)."""
        return bool(self.visible_many(observer, target, tolerance, unknown_occludes)[0])


def _numba_kernel(backend: str):
    """The compiled traversal for ``backend``, or None for the numpy path."""
    if backend not in ("auto", "numpy", "numba"):
        raise GeometryError(f"backend {backend!r} is not known; accepted: auto, numpy, numba")
    if backend == "numpy":
        return None
    try:
        from . import _raycast_numba
    except ImportError as exc:
        if backend == "numba":
            raise GeometryError(
                "backend 'numba' needs numba (a dependency of victimfusion: "
                f"pip install numba) ({exc})"
            ) from exc
        return None
    return _raycast_numba.walk_many


class GridRayCaster(RayCaster):
    """Ray casting through an :class:`~victimfusion.geometry.grid.OccupancyGrid` (4.1.2, 5.1).

    Args:
        grid: The occupancy grid.
        floor: Height of the floor plane in ``map`` (metres).
        ceiling: Height of the ceiling plane (metres); walls are assumed to
            reach it.
        max_range: Default ray length in metres.
        occupied_threshold: Cells with occupancy ≥ this (0–100) are
            obstacles; map_server's default ``occupied_thresh`` is 0.65.
        backend: How :meth:`cast_many` and visibility walk the grid:
            ``numpy`` (lock-step vectorised), ``numba`` (compiled loop,
            installed with victimfusion) or ``auto`` (numba when
            installed). All give the same results; :meth:`cast` is always a
            plain Python loop.

    Raises:
        GeometryError: When ``floor >= ceiling`` or a value is out of range.
    """

    def __init__(
        self,
        grid: OccupancyGrid,
        floor: float = 0.0,
        ceiling: float = 2.5,
        max_range: float = math.inf,
        occupied_threshold: int = 65,
        backend: str = "auto",
    ) -> None:
        if not (math.isfinite(floor) and math.isfinite(ceiling) and floor < ceiling):
            raise GeometryError(
                f"need finite floor < ceiling, got floor={floor!r}, ceiling={ceiling!r}"
            )
        if not (isinstance(max_range, (int, float)) and max_range > 0.0):
            raise GeometryError(f"max_range must be > 0, got {max_range!r}")
        if not 0 <= occupied_threshold <= 100:
            raise GeometryError(f"occupied_threshold must be in 0..100, got {occupied_threshold!r}")
        self._numba = _numba_kernel(backend)
        self.backend = "numba" if self._numba is not None else "numpy"
        self.grid = grid
        self.floor, self.ceiling, self.max_range = float(floor), float(ceiling), float(max_range)
        self.occupied_threshold = int(occupied_threshold)
        cells = np.full(grid.data.shape, _CELL_FREE, dtype=np.int8)
        cells[grid.data >= self.occupied_threshold] = _CELL_OBSTACLE
        cells[grid.data < 0] = _CELL_UNKNOWN
        self._cells = cells
        x, y, yaw = grid.origin
        self._ox, self._oy, self._cos, self._sin = x, y, math.cos(yaw), math.sin(yaw)

    @property
    def resolution(self) -> float:
        return self.grid.resolution

    # -- set-up shared by both traversals --------------------------------

    def _setup(self, starts: np.ndarray, dirs: np.ndarray):
        """Per-ray traversal state in cell units (Amanatides–Woo initialisation)."""
        res = self.grid.resolution
        px, py = starts[:, 0] - self._ox, starts[:, 1] - self._oy
        gx = (self._cos * px + self._sin * py) / res
        gy = (-self._sin * px + self._cos * py) / res
        dx = self._cos * dirs[:, 0] + self._sin * dirs[:, 1]
        dy = -self._sin * dirs[:, 0] + self._cos * dirs[:, 1]
        col, row = np.floor(gx), np.floor(gy)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            step_c = np.sign(dx).astype(np.int64)
            step_r = np.sign(dy).astype(np.int64)
            delta_c = np.where(dx != 0.0, res / np.abs(dx), np.inf)
            delta_r = np.where(dy != 0.0, res / np.abs(dy), np.inf)
            next_c = np.where(
                dx > 0.0,
                (col + 1.0 - gx) * res / dx,
                np.where(dx < 0.0, (gx - col) * res / -dx, np.inf),
            )
            next_r = np.where(
                dy > 0.0,
                (row + 1.0 - gy) * res / dy,
                np.where(dy < 0.0, (gy - row) * res / -dy, np.inf),
            )
        big = float(max(self.grid.width, self.grid.height) + 2)
        col = np.clip(col, -big, big).astype(np.int64)
        row = np.clip(row, -big, big).astype(np.int64)
        return col, row, step_c, step_r, next_c, next_r, delta_c, delta_r

    def _finish(self, starts, dirs, dist, codes) -> RayHits:
        points = starts + dirs * dist[:, None]  # eq. 4.8
        return RayHits(points, dist, codes)

    # -- one ray: a plain loop --------------------------------------------

    def cast(self, start: object, direction: object, max_range: float | None = None) -> RayHit:
        """Cast one ray (the ``raycasting`` service), walking the grid cell by cell.

        Args:
            start: (3,) start in ``map``; its height must lie between floor and ceiling.
            direction: (3,) direction of any non-zero length.
            max_range: Metres; default :attr:`max_range`.

        Raises:
            GeometryError: For NaN, a zero-length direction, or a start below
                the floor or above the ceiling.
        """
        default = self.max_range if max_range is None else max_range
        s, d, r = prepare_rays(start, direction, default)
        if len(s) != 1:
            raise GeometryError("cast() takes one ray; use cast_many() for several")
        self._check_heights(s)
        limit, limit_code = self._limits(s, d, r)
        dist, code = self._walk_one(s, d, float(limit[0]), int(limit_code[0]), False)
        return self._finish(s, d, np.array([dist]), np.array([code], dtype=np.int8))[0]

    def _walk_one(self, s, d, limit: float, limit_code: int, unknown_passes: bool):
        col_a, row_a, sc_a, sr_a, nc_a, nr_a, dc_a, dr_a = self._setup(s, d)
        col, row, step_c, step_r = int(col_a[0]), int(row_a[0]), int(sc_a[0]), int(sr_a[0])
        next_c, next_r = float(nc_a[0]), float(nr_a[0])
        delta_c, delta_r = float(dc_a[0]), float(dr_a[0])
        width, height, cells = self.grid.width, self.grid.height, self._cells
        if not (0 <= col < width and 0 <= row < height):
            return 0.0, _BORDER
        while True:
            if next_c < next_r:
                t = next_c
                if t >= limit:
                    return limit, limit_code
                col += step_c
                next_c += delta_c
            else:
                t = next_r
                if t >= limit:
                    return limit, limit_code
                row += step_r
                next_r += delta_r
            if not (0 <= col < width and 0 <= row < height):
                return t, _BORDER
            cell = cells[row, col]
            if cell == _CELL_OBSTACLE:
                return t, _OBSTACLE
            if cell == _CELL_UNKNOWN and not unknown_passes:
                return t, _UNKNOWN

    # -- many rays: lock-step numpy ----------------------------------------

    def cast_many(self, starts: object, directions: object, max_range: object = None) -> RayHits:
        """Cast many rays at once (vectorised numpy; same results as :meth:`cast`).

        Raises:
            GeometryError: As :meth:`cast`, naming the offending ray.
        """
        default = self.max_range if max_range is None else max_range
        s, d, r = prepare_rays(starts, directions, default)
        self._check_heights(s)
        dist, codes = self._walk_many(s, d, r, unknown_passes=False)
        return self._finish(s, d, dist, codes)

    def _walk_many(self, s, d, max_range, unknown_passes: bool, floor=None, ceiling=None):
        n = len(s)
        limit, limit_code = self._limits(s, d, max_range, floor, ceiling)
        col, row, step_c, step_r, next_c, next_r, delta_c, delta_r = self._setup(s, d)
        width, height, cells = self.grid.width, self.grid.height, self._cells
        dist = np.zeros(n)
        codes = np.full(n, _BORDER, dtype=np.int8)
        if self._numba is not None:
            return self._numba(
                col,
                row,
                step_c,
                step_r,
                next_c,
                next_r,
                delta_c,
                delta_r,
                limit,
                limit_code,
                cells,
                bool(unknown_passes),
                dist,
                codes,
            )
        active = np.flatnonzero((col >= 0) & (col < width) & (row >= 0) & (row < height))
        while active.size:
            nc, nr = next_c[active], next_r[active]
            along_c = nc < nr
            t = np.where(along_c, nc, nr)
            stop = t >= limit[active]
            if stop.any():
                done = active[stop]
                dist[done], codes[done] = limit[done], limit_code[done]
                keep = ~stop
                active, along_c, t = active[keep], along_c[keep], t[keep]
            ac, ar = active[along_c], active[~along_c]
            col[ac] += step_c[ac]
            next_c[ac] += delta_c[ac]
            row[ar] += step_r[ar]
            next_r[ar] += delta_r[ar]
            c, w = col[active], row[active]
            out = (c < 0) | (c >= width) | (w < 0) | (w >= height)
            if out.any():
                done = active[out]
                dist[done], codes[done] = t[out], _BORDER
                keep = ~out
                active, t, c, w = active[keep], t[keep], c[keep], w[keep]
            cell = cells[w, c]
            hit = cell == _CELL_OBSTACLE
            unknown = (cell == _CELL_UNKNOWN) & (not unknown_passes)
            ended = hit | unknown
            if ended.any():
                done = active[ended]
                dist[done] = t[ended]
                codes[done] = np.where(hit[ended], _OBSTACLE, _UNKNOWN)
                active = active[~ended]
        return dist, codes

    def _entry_distance(self, starts: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """How far each ray travels before it enters the grid (0 inside, inf never)."""
        px, py = starts[:, 0] - self._ox, starts[:, 1] - self._oy
        x = self._cos * px + self._sin * py
        y = -self._sin * px + self._cos * py
        dx = self._cos * dirs[:, 0] + self._sin * dirs[:, 1]
        dy = -self._sin * dirs[:, 0] + self._cos * dirs[:, 1]
        near = np.zeros(len(starts))
        far = np.full(len(starts), np.inf)
        for pos, d, size in (
            (x, dx, self.grid.width * self.grid.resolution),
            (y, dy, self.grid.height * self.grid.resolution),
        ):
            with np.errstate(divide="ignore", invalid="ignore"):
                t0, t1 = (0.0 - pos) / d, (size - pos) / d
            lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
            parallel = d == 0.0
            outside = parallel & ((pos < 0.0) | (pos > size))
            lo = np.where(parallel, -np.inf, lo)
            hi = np.where(parallel, np.where(outside, -np.inf, np.inf), hi)
            near, far = np.maximum(near, lo), np.minimum(far, hi)
        return np.where(near <= far, near, np.inf)

    def _reaches(self, observer, targets, tolerance, unknown_occludes):
        offset = targets - observer
        length = np.linalg.norm(offset, axis=1)
        s = np.broadcast_to(observer, targets.shape)
        self._check_heights(s[:1])
        dirs = offset / length[:, None]
        # An observer outside the grid: walk each ray from where it enters the grid
        # (a ray that never enters before its target passes no cell).
        entry = self._entry_distance(np.array(s), dirs)
        if (entry > 0.0).any():
            never = entry >= length - tolerance
            shift = np.where(never | (entry <= 0.0), 0.0, entry + 1e-9)
            starts = np.array(s) + dirs * shift[:, None]
            reach = self._reaches_inside(
                starts, dirs, length - tolerance - shift, tolerance, unknown_occludes
            )
            return reach | never
        return self._reaches_inside(
            np.array(s), dirs, length - tolerance, tolerance, unknown_occludes
        )

    def _reaches_inside(self, starts, dirs, lengths, tolerance, unknown_occludes):
        # The tolerance applies vertically too: a track on the floor whose mean
        # height is a little below the plane stays visible even at a grazing angle.
        _, codes = self._walk_many(
            starts,
            dirs,
            np.maximum(lengths, 0.0),
            not unknown_occludes,
            floor=self.floor - tolerance,
            ceiling=self.ceiling + tolerance,
        )
        return (codes == _MAX_RANGE) | (codes == _BORDER)
