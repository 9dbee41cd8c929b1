"""Small synthetic RGB-D scenes with known holes, for the detectors' tests and benchmarks.

Each scene is a handful of planes and boxes in the camera's optical frame (z
forward, x right, y down; metres), rendered with a z-buffer into an ideal
depth image and a flat-shaded colour image. :mod:`victimfusion.sim.depth_noise`
turns the ideal depth into what a Kinect or a stereo camera would measure.

The scenes without holes (:data:`HOLE_FREE`) are an office, a staircase, a
corridor and a living room: the places a real camera's dropouts, edges and
dark surfaces made the thesis' hole detector report dozens of false holes.
:func:`holed_wall` is a wall with recesses of known size and place.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..geometry.camera import PinholeCamera

__all__ = [
    "HOLE_FREE",
    "Box",
    "Plane",
    "Scene",
    "holed_wall",
    "render",
    "scene",
]


@dataclass(frozen=True)
class Plane:
    """The plane n·p = d (optical frame), in one grey value (0-255)."""

    normal: tuple[float, float, float]
    d: float
    grey: int = 150


@dataclass(frozen=True)
class Box:
    """An axis-aligned box from ``lo`` to ``hi`` (optical frame, metres)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    grey: int = 120


@dataclass(frozen=True)
class Scene:
    """A scene: its parts and the holes it holds (pixel boxes u0, v0, u1, v1)."""

    name: str
    parts: tuple[Plane | Box, ...]
    holes_px: tuple[tuple[int, int, int, int], ...] = field(default=())


def _rays(camera: PinholeCamera) -> np.ndarray:
    u = np.arange(camera.width, dtype=np.float64)
    v = np.arange(camera.height, dtype=np.float64)
    uu, vv = np.meshgrid(u, v)
    return np.stack([(uu - camera.cx) / camera.fx, (vv - camera.cy) / camera.fy,
                     np.ones_like(uu)], axis=-1)


def render(scene_: Scene, camera: PinholeCamera) -> tuple[np.ndarray, np.ndarray]:
    """The ideal depth (float64 metres along z, NaN = nothing) and BGR colour of a scene."""
    rays = _rays(camera)
    shape = rays.shape[:2]
    depth = np.full(shape, np.inf)
    grey = np.zeros(shape, dtype=np.uint8)
    for part in scene_.parts:
        if isinstance(part, Plane):
            denom = rays @ np.asarray(part.normal, dtype=np.float64)
            with np.errstate(divide="ignore", invalid="ignore"):
                t = np.where(denom > 1e-9, part.d / denom, np.inf)
            t[t <= 0] = np.inf
        else:
            lo, hi = np.asarray(part.lo, float), np.asarray(part.hi, float)
            with np.errstate(divide="ignore", invalid="ignore"):
                t0 = lo / rays
                t1 = hi / rays
            near = np.nanmax(np.minimum(t0, t1), axis=-1)
            far = np.nanmin(np.maximum(t0, t1), axis=-1)
            t = np.where((far >= near) & (near > 0), near, np.inf)
        closer = t < depth
        depth[closer] = t[closer]
        grey[closer] = part.grey
    depth[~np.isfinite(depth)] = np.nan  # rays z = 1: t is the depth along z
    # A little shading texture, so the colour image is not flat (stereo matching, faces).
    rng = np.random.default_rng(7)
    texture = rng.integers(-6, 7, shape)
    shaded = np.clip(grey.astype(np.int16) + texture, 0, 255).astype(np.uint8)
    shaded[grey <= 30] = grey[grey <= 30]  # dark stays dark
    return depth, np.repeat(shaded[:, :, None], 3, axis=2)


def _floor(y: float = 0.9, grey: int = 140) -> Plane:
    return Plane((0.0, 1.0, 0.0), y, grey)


def _office() -> Scene:
    return Scene("office", (
        _floor(),
        Plane((0.0, 0.0, 1.0), 4.2, 170),  # back wall
        Plane((1.0, 0.0, 0.0), 2.0, 160),  # right wall x = 2.0
        Box((-1.2, 0.1, 2.2), (0.6, 0.15, 3.0), 110),  # desk top
        Box((-1.15, 0.15, 2.3), (-1.1, 0.9, 2.35), 90),  # desk leg
        Box((0.5, 0.15, 2.3), (0.55, 0.9, 2.35), 90),  # desk leg
        Box((-0.6, -0.35, 2.6), (0.1, 0.1, 2.7), 15),  # a black monitor
        Box((0.9, -0.3, 1.6), (1.4, 0.9, 2.1), 120),  # a cabinet
        Box((-0.3, -0.6, 1.5), (0.1, 0.9, 1.7), 100),  # a person
        Box((-0.2, -0.85, 1.55), (0.0, -0.6, 1.65), 180),  # their head
        Box((-2.0, -1.2, 3.4), (-1.2, 0.9, 3.9), 60),  # a shelf
    ))


def _staircase() -> Scene:
    parts: list[Plane | Box] = [_floor(0.6, 130), Plane((0.0, 0.0, 1.0), 6.0, 170)]
    for i in range(10):  # steps of 0.18 m rise and 0.28 m run, 1.2 m wide
        z = 1.2 + 0.28 * i
        parts.append(Box((-0.6, 0.6 - 0.18 * (i + 1), z), (0.6, 0.6, 6.0), 150 - 6 * i))
    parts += [Box((-1.6, -2.0, 0.5), (-0.6, 0.6, 6.0), 175),  # side walls
              Box((0.6, -2.0, 0.5), (1.6, 0.6, 6.0), 175)]
    return Scene("staircase", tuple(parts))


def _corridor() -> Scene:
    return Scene("corridor", (
        _floor(0.5, 120),
        Plane((0.0, -1.0, 0.0), 1.9, 200),  # ceiling 1.9 m above the camera
        Plane((1.0, 0.0, 0.0), 0.9, 180),  # right wall
        Plane((-1.0, 0.0, 0.0), 0.9, 180),  # left wall
        Box((-0.9, -1.9, 3.0), (-0.75, 0.5, 3.1), 160),  # a pillar
        Box((0.6, -0.2, 2.0), (0.9, 0.5, 2.6), 25),  # a dark bin
        Plane((0.0, 0.0, 1.0), 9.0, 170),  # far end, out of range
    ))


def _living_room() -> Scene:
    return Scene("living_room", (
        _floor(0.8, 100),
        Plane((0.0, 0.0, 1.0), 3.6, 190),  # back wall
        Box((-1.6, 0.2, 2.6), (0.4, 0.8, 3.4), 70),  # sofa seat
        Box((-1.6, -0.3, 3.1), (0.4, 0.2, 3.4), 70),  # sofa back
        Box((-0.5, 0.35, 1.5), (0.5, 0.42, 2.1), 140),  # coffee table top
        Box((0.8, -0.6, 3.3), (1.9, 0.05, 3.45), 10),  # a black TV
        Box((0.5, 0.1, 1.2), (0.8, 0.8, 1.5), 200),  # a white box
    ))


#: Scenes without holes (their enclosed areas are extrusions, stairs, frames).
HOLE_FREE = ("office", "staircase", "corridor", "living_room")

_SCENES = {"office": _office, "staircase": _staircase, "corridor": _corridor,
           "living_room": _living_room}


def scene(name: str) -> Scene:
    """One of the hole-free scenes by name (:data:`HOLE_FREE`).

    Raises:
        KeyError: naming the known scenes.
    """
    try:
        return _SCENES[name]()
    except KeyError:
        raise KeyError(f"unknown scene {name!r}; known: {', '.join(_SCENES)}") from None


def holed_wall(
    camera: PinholeCamera,
    wall_m: float = 2.5,
    holes: tuple[tuple[float, float, float, float], ...] = (
        (-0.6, -0.3, 0.15, 0.3), (0.1, -0.4, 0.3, 0.4), (0.5, 0.3, 0.2, 0.5)),
) -> Scene:
    """A wall ``wall_m`` ahead with recesses (x, y, side, depth in metres) and their pixel boxes.

    Each recess is a square opening of ``side`` metres centred at (x, y) on the
    wall, ``depth`` metres deep (a box open towards the camera).
    """
    parts: list[Plane | Box] = []
    boxes = []
    half_w = 4.0
    for x, y, side, deep in holes:
        s = side / 2.0
        boxes.append((x - s, y - s, x + s, y + s, deep))
    # The wall as boxes around the openings: one slab per row band is simpler as
    # a wall plane behind the recesses, and the recess interiors as far planes
    # clipped by front slabs. Here: the wall is a thin box with the openings cut
    # by splitting it into strips.
    ys = sorted({-half_w, half_w, *[b[1] for b in boxes], *[b[3] for b in boxes]})
    for y0, y1 in zip(ys[:-1], ys[1:], strict=True):
        xs_open = sorted((b[0], b[2]) for b in boxes if b[1] <= y0 and b[3] >= y1)
        x = -half_w
        for x0, x1 in xs_open:
            if x0 > x:
                parts.append(Box((x, y0, wall_m), (x0, y1, wall_m + 0.05), 160))
            x = max(x, x1)
        if x < half_w:
            parts.append(Box((x, y0, wall_m), (half_w, y1, wall_m + 0.05), 160))
    for x0, y0, x1, y1, deep in boxes:
        # The back of the recess, wider than the opening so every ray through it ends there.
        grow = max(abs(x0), abs(x1), abs(y0), abs(y1)) * deep / wall_m + 0.02
        parts.append(Box((x0 - grow, y0 - grow, wall_m + deep),
                         (x1 + grow, y1 + grow, wall_m + deep + 0.05), 90))
    parts.append(Plane((0.0, 0.0, 1.0), wall_m + 2.0, 170))
    holes_px = []
    for x0, y0, x1, y1, _ in boxes:
        u0, u1 = camera.cx + camera.fx * x0 / wall_m, camera.cx + camera.fx * x1 / wall_m
        v0, v1 = camera.cy + camera.fy * y0 / wall_m, camera.cy + camera.fy * y1 / wall_m
        holes_px.append((int(u0), int(v0), int(np.ceil(u1)), int(np.ceil(v1))))
    return Scene(f"holed_wall_{wall_m:g}m", tuple(parts), tuple(holes_px))
