"""The simulated world: the occupancy grid and the robots' motion (thesis 5.6).

"The class SimWorld subscribes the OccupancyGrid, which can be loaded from an
image, and uses it as the 2d world of the simulation." Here the grid is
either loaded with :meth:`OccupancyGrid.load` (ROS ``map_server`` format) or
rasterised from the scenario's wall segments. A robot drives from waypoint to
waypoint at each waypoint's speed, facing its direction of travel, and stands
for the waypoint's dwell time (the robot of test 6.3 "drives from one
location to another and then observes the objects from the new location for
a few seconds").
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import GeometryError, ScenarioError
from ..geometry.grid import FREE, OCCUPIED, OccupancyGrid
from .scenario import MapSpec, RobotSpec, WallSpec

__all__ = ["RobotPath", "build_grid", "rasterise_walls"]


def rasterise_walls(
    walls: tuple[WallSpec, ...] | list[WallSpec],
    bounds: tuple[float, float, float, float],
    resolution: float,
) -> OccupancyGrid:
    """An :class:`OccupancyGrid` of ``bounds`` with every cell within half a wall's thickness
    of its segment occupied (100), all others free (0).

    A wall thinner than a cell still occupies the cells its centre line crosses.
    """
    x0, y0, x1, y1 = bounds
    width = max(1, int(math.ceil((x1 - x0) / resolution - 1e-9)))
    height = max(1, int(math.ceil((y1 - y0) / resolution - 1e-9)))
    data = np.full((height, width), FREE, dtype=np.int8)
    cx = x0 + (np.arange(width) + 0.5) * resolution
    cy = y0 + (np.arange(height) + 0.5) * resolution
    for wall in walls:
        a = np.asarray(wall.start, dtype=float)
        b = np.asarray(wall.end, dtype=float)
        half = max(wall.thickness / 2.0, resolution * math.sqrt(0.5))
        lo = np.minimum(a, b) - half
        hi = np.maximum(a, b) + half
        cols = np.flatnonzero((cx >= lo[0]) & (cx <= hi[0]))
        rows = np.flatnonzero((cy >= lo[1]) & (cy <= hi[1]))
        if len(cols) == 0 or len(rows) == 0:
            continue
        px, py = np.meshgrid(cx[cols], cy[rows])
        ab = b - a
        denom = float(ab @ ab)
        if denom == 0.0:
            t = np.zeros_like(px)
        else:
            t = np.clip(((px - a[0]) * ab[0] + (py - a[1]) * ab[1]) / denom, 0.0, 1.0)
        dist = np.hypot(px - (a[0] + t * ab[0]), py - (a[1] + t * ab[1]))
        block = data[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
        block[dist <= half] = OCCUPIED
    return OccupancyGrid(data, resolution, (x0, y0, 0.0))


def build_grid(spec: MapSpec, base_dir: str | Path, source: str = "<scenario>") -> OccupancyGrid:
    """The scenario's world as an occupancy grid (from ``map.file`` or ``map.walls``).

    Raises:
        ScenarioError: the map file cannot be loaded (naming ``map.file``).
    """
    if spec.file is not None:
        path = Path(spec.file)
        if not path.is_absolute():
            path = Path(base_dir) / path
        try:
            return OccupancyGrid.load(path)
        except GeometryError as exc:
            raise ScenarioError(f"{source}: map.file = {spec.file!r}: {exc}") from None
    assert spec.bounds is not None
    return rasterise_walls(spec.walls, spec.bounds, spec.resolution)


@dataclass(frozen=True)
class _Leg:
    t0: float
    t1: float
    start: np.ndarray
    end: np.ndarray
    yaw: float
    moving: bool


class RobotPath:
    """The pose (x, y, yaw) of a robot at any time: waypoints, speeds and dwell times.

    Turning is instantaneous; while driving the robot faces its direction of
    travel; while dwelling it faces the waypoint's ``yaw_deg`` (or keeps its
    heading). After the last waypoint it stands still.
    """

    def __init__(self, robot: RobotSpec) -> None:
        self.robot = robot
        legs: list[_Leg] = []
        t = 0.0
        pos = np.asarray(robot.position, dtype=float)
        yaw = math.radians(robot.yaw_deg)
        for wp in robot.waypoints:
            target = np.asarray(wp.position, dtype=float)
            step = target - pos
            length = float(np.hypot(*step))
            if length > 1e-9:
                yaw = math.atan2(step[1], step[0])
                dt = length / wp.speed
                legs.append(_Leg(t, t + dt, pos, target, yaw, True))
                t += dt
            pos = target
            if wp.yaw_deg is not None:
                yaw = math.radians(wp.yaw_deg)
            if wp.dwell > 0.0:
                legs.append(_Leg(t, t + wp.dwell, pos, pos, yaw, False))
                t += wp.dwell
        self._legs = legs
        self._final = (pos, yaw)
        #: When the robot reaches its last waypoint and has dwelled there.
        self.duration = t

    def pose(self, t: float) -> tuple[float, float, float]:
        """(x, y, yaw in radians) at time ``t`` seconds."""
        for leg in self._legs:
            if t < leg.t1:
                if not leg.moving or leg.t1 <= leg.t0:
                    return float(leg.start[0]), float(leg.start[1]), leg.yaw
                f = max(0.0, (t - leg.t0) / (leg.t1 - leg.t0))
                p = leg.start + f * (leg.end - leg.start)
                return float(p[0]), float(p[1]), leg.yaw
        pos, yaw = self._final  # after the last leg (a turn on the spot has none)
        return float(pos[0]), float(pos[1]), yaw

    def polyline(self) -> np.ndarray:
        """The driven path as (n, 2) points, start first (for the report)."""
        pts = [np.asarray(self.robot.position, dtype=float)]
        pts.extend(np.asarray(wp.position, dtype=float) for wp in self.robot.waypoints)
        return np.vstack(pts)
