"""The 3D arena of a scenario (``arena:``) and the surfaces and ground truth it makes.

The feature-level simulator (thesis 5.6) is "run in 2d to keep it fast and
simple"; the sensor-level run renders this arena instead, so the real
detectors (4.2) see colour, depth and thermal images. Everything is a
textured rectangle (:class:`~victimfusion.sim.render.Surface`):

* ``walls``: vertical walls with a height, a texture and ``openings``
  (rectangular or round holes, Figure 4.5(a)); an opening can lead into a
  recess (a small box behind the wall) with a heating pad at its back.
  ``walls_from_map: HEIGHT`` extrudes the 2D map's wall segments.
* ``boxes``: axis-aligned boxes, each side closed unless listed in ``open``
  (``top``, ``+x``, ``-x``, ``+y``, ``-y``); ``ramps``: sloped rectangles.
* the floor (z = 0) and optionally a ceiling.
* ``victims``: a head with a real face photo at a metric size (the
  cascade's face box is ``face_height_m`` tall), a torso of clothing
  temperature, an optional moving arm; persons and baby dolls.
* ``qr_sheets``: a sheet with QR codes (segno) of given texts and sizes.
* ``decoys``: things that fool detectors: a face-like wood grain, a poster
  with a face, a radiator at 60 °C, a warm reflection on a wall (thermal
  only), a dark corner (no depth readings), a moving curtain.

Positions are in ``map`` with z above the floor; ``yaw_deg`` of a victim,
sheet or decoy is the direction its front faces. :class:`Arena` builds the
surfaces of an instant and the ground truth: one :class:`Thing` per victim,
named opening, QR sheet (ground-truth objects) and decoy (persistent false
features), each with its true features.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..settings.types import Flag, Integer, Number
from .render import THERMAL, VISIBLE, Surface
from .textures import ASTRONAUT_FACE_FRACTION, face_texture, qr_texture, surface_texture, wood_grain

__all__ = [
    "Arena",
    "ArenaSpec",
    "BoxSpec",
    "DecoySpec",
    "OpeningSpec",
    "QrCodeSpec",
    "QrSheetSpec",
    "RampSpec",
    "Thing",
    "TruthFeature",
    "VictimSpec",
    "Wall3DSpec",
]

Vec2 = tuple[Number, Number]
Vec3 = tuple[Number, Number, Number]
BGR = tuple[Integer, Integer, Integer]


class _Spec(BaseModel):
    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


class MotionSpec(_Spec):
    """A periodic motion: ``amplitude_m`` · sin(2π · ``frequency_hz`` · t)."""

    amplitude_m: Number = Field(default=0.05, ge=0.0, le=2.0)
    frequency_hz: Number = Field(default=0.5, gt=0.0, le=50.0)


class OpeningSpec(_Spec):
    """A hole in a wall (Figure 4.5(a)); a named one is a ground-truth object.

    ``at`` is the centre's distance along the wall from its start, ``z`` its
    height above the floor. ``recess_m`` closes it with a box that deep behind
    the wall (null: a hole through the wall); ``heat_c`` puts a heating pad of
    that temperature at the recess' back (a ``heated_hole``).
    """

    name: str | None = None
    at: Number = Field(ge=0.0)
    z: Number = Field(ge=0.0)
    width: Number = Field(gt=0.0, le=5.0)
    height: Number | None = Field(default=None, gt=0.0, le=5.0)
    shape: Literal["rect", "circle"] = "rect"
    recess_m: Number | None = Field(default=0.3, gt=0.0, le=5.0)
    heat_c: Number | None = Field(default=None, ge=-50.0, le=500.0)
    type: str | None = None
    features: dict[str, str] = Field(default_factory=dict)

    @property
    def size(self) -> tuple[float, float]:
        """(width, height) in metres."""
        return self.width, self.height if self.height is not None else self.width


class Wall3DSpec(_Spec):
    """A vertical wall from ``start`` to ``end``; its front faces ``front`` of that direction."""

    start: Vec2
    end: Vec2
    height: Number = Field(default=1.2, gt=0.0, le=20.0)
    base: Number = Field(default=0.0, ge=0.0)
    thickness: Number = Field(default=0.05, gt=0.0)
    front: Literal["left", "right"] = "left"
    texture: str = "wood"
    tile_m: Number = Field(default=0.6, gt=0.0)
    openings: tuple[OpeningSpec, ...] = ()
    in_map: Flag = True

    @model_validator(mode="after")
    def _openings_inside(self) -> Wall3DSpec:
        length = math.dist(self.start, self.end)
        if length <= 0.0:
            raise ValueError("start and end must differ")
        for i, o in enumerate(self.openings):
            w, h = o.size
            if not (w / 2 <= o.at <= length - w / 2):
                raise ValueError(
                    f"openings.{i}.at = {o.at}: the opening ({w} m wide) must lie on the wall "
                    f"(0 .. {length:.3f} m)"
                )
            if not (self.base + h / 2 <= o.z <= self.base + self.height - h / 2):
                raise ValueError(
                    f"openings.{i}.z = {o.z}: the opening ({h} m high) must lie inside the wall "
                    f"({self.base} .. {self.base + self.height} m)"
                )
        return self


class BoxSpec(_Spec):
    """An axis-aligned box from ``min`` to ``max``; the sides in ``open`` are left out."""

    min: Vec3
    max: Vec3
    open: tuple[Literal["top", "bottom", "+x", "-x", "+y", "-y"], ...] = ()
    texture: str = "wood"
    tile_m: Number = Field(default=0.6, gt=0.0)
    in_map: Flag = True

    @model_validator(mode="after")
    def _ordered(self) -> BoxSpec:
        if not all(a < b for a, b in zip(self.min, self.max, strict=True)):
            raise ValueError(f"min {self.min} must be below max {self.max} on every axis")
        return self


class RampSpec(_Spec):
    """A ramp ``width`` wide rising by ``rise`` from ``start`` (low edge's centre) to ``end``."""

    start: Vec2
    end: Vec2
    width: Number = Field(default=1.0, gt=0.0)
    rise: Number = Field(default=0.3, ge=0.0)
    texture: str = "wood"
    tile_m: Number = Field(default=0.6, gt=0.0)


class VictimSpec(_Spec):
    """A person or a baby doll: a head with a face photo, a torso, an optional moving arm.

    ``position`` is the face's centre. ``face_height_m`` is the height of the
    box the Haar cascade frames (4.2.2: "the face's height in meter"): about
    0.22 m for an adult, 0.10 m for a doll. ``skin_c``/``body_c`` are the
    head's and torso's temperatures (null: room temperature, e.g. a doll;
    a doll on a heating pad has ``body_c: 38``). ``hole`` names the opening
    it is seen through (the hole then belongs to this victim).
    """

    name: str = Field(min_length=1)
    type: str = "victim"
    kind: Literal["person", "doll"] = "person"
    position: Vec3
    yaw_deg: Number = 180.0
    face: str | None = None
    face_height_m: Number | None = Field(default=None, gt=0.0, le=1.0)
    skin_c: Number | None = Field(default=None, ge=-50.0, le=500.0)
    body_c: Number | None = Field(default=None, ge=-50.0, le=500.0)
    clothing_bgr: BGR = (140, 70, 40)
    body: Flag = True
    limb_motion: MotionSpec | None = None
    hole: str | None = None
    features: dict[str, str] = Field(default_factory=dict)

    @property
    def face_name(self) -> str:
        """The face texture (``astronaut`` for persons, ``doll`` for dolls by default)."""
        return self.face or ("doll" if self.kind == "doll" else "astronaut")

    @property
    def face_m(self) -> float:
        """The face's height in metres."""
        if self.face_height_m is not None:
            return self.face_height_m
        return 0.10 if self.kind == "doll" else 0.22

    @property
    def temperatures(self) -> tuple[float | None, float | None]:
        """(skin, body) temperatures; persons default to 34 °C skin and 30 °C clothing."""
        if self.kind == "person":
            return (
                34.0 if self.skin_c is None else self.skin_c,
                30.0 if self.body_c is None else self.body_c,
            )
        return self.skin_c, self.body_c


class QrCodeSpec(_Spec):
    """One code on a sheet: its ``text`` (default ``<sheet>/<index>``), side and place."""

    text: str | None = None
    size_m: Number = Field(default=0.09, gt=0.0, le=2.0)  # the modules, without quiet zone
    offset: Vec2 = (0.0, 0.0)  # (right, up) from the sheet's centre, seen from the front
    feature: str | None = None


class QrSheetSpec(_Spec):
    """A sheet of paper with QR codes (4.2.5) at ``position``, facing ``yaw_deg``."""

    name: str = Field(min_length=1)
    type: str = "qr_code"
    position: Vec3
    yaw_deg: Number = 180.0
    size: Vec2 = (0.21, 0.297)
    codes: tuple[QrCodeSpec, ...] = Field(min_length=1)


DecoyKind = Literal[
    "wood_face", "poster", "radiator", "warm_reflection", "dark_corner", "curtain",
    "engine", "pipe", "sunlit_rubble",
]
_DECOY_FEATURE = {
    "wood_face": "face",
    "poster": "face",
    "radiator": "heat",
    "warm_reflection": "heat",
    "dark_corner": "hole",
    "curtain": "motion",
    "engine": "heat",
    "pipe": "heat",
    "sunlit_rubble": "heat",
}
_DECOY_SIZE = {
    "wood_face": (0.3, 0.3),
    "poster": (0.42, 0.42),
    "radiator": (0.6, 0.4),
    "warm_reflection": (0.3, 0.25),
    "dark_corner": (0.3, 0.25),
    "curtain": (0.8, 1.0),
    "engine": (0.5, 0.4),
    "pipe": (1.0, 0.08),
    "sunlit_rubble": (0.6, 0.35),
}
#: Surface temperatures (C) of the hot decoys when the decoy gives none.
_DECOY_TEMPERATURE = {
    "radiator": 60.0, "warm_reflection": 33.0, "engine": 75.0, "pipe": 85.0,
    "sunlit_rubble": 30.0,
}  # fmt: skip


class DecoySpec(_Spec):
    """Something that fools a detector (chapter 6's false features).

    ``wood_face``/``poster`` fool the face detector, ``radiator`` (60 °C by
    default), ``engine`` (75 °C), ``pipe`` (85 °C), ``sunlit_rubble`` (30 °C) and
    ``warm_reflection`` (a warm patch on a wall, 33 °C, thermal only) the
    heat detector (``temperature_c`` sets another surface temperature),
    ``dark_corner`` (no depth readings) the hole detector,
    ``curtain`` (swaying by ``motion``) the motion detector. ``feature`` is
    the simulated feature type its false features count as.
    """

    name: str = Field(min_length=1)
    kind: DecoyKind
    position: Vec3
    yaw_deg: Number = 180.0
    size: Vec2 | None = None
    temperature_c: Number | None = Field(default=None, ge=-50.0, le=500.0)
    motion: MotionSpec | None = None
    feature: str | None = None

    @property
    def extent(self) -> tuple[float, float]:
        """(width, height) in metres."""
        return self.size if self.size is not None else _DECOY_SIZE[self.kind]

    @property
    def feature_type(self) -> str:
        """The config feature type it fools."""
        return _DECOY_FEATURE[self.kind]


class ArenaSpec(_Spec):
    """The 3D arena for ``victimfusion run --sensor-level`` (see the module docstring)."""

    walls_from_map: Number | None = Field(default=None, gt=0.0, le=20.0)
    wall_texture: str = "wood"
    floor_texture: str = "gravel"
    ceiling: Number | None = Field(default=None, gt=0.0)
    ambient_c: Number = Field(default=20.0, ge=-50.0, le=60.0)
    walls: tuple[Wall3DSpec, ...] = ()
    boxes: tuple[BoxSpec, ...] = ()
    ramps: tuple[RampSpec, ...] = ()
    victims: tuple[VictimSpec, ...] = ()
    qr_sheets: tuple[QrSheetSpec, ...] = ()
    decoys: tuple[DecoySpec, ...] = ()

    @model_validator(mode="after")
    def _names(self) -> ArenaSpec:
        names: list[str] = [v.name for v in self.victims] + [q.name for q in self.qr_sheets]
        names += [d.name for d in self.decoys]
        openings = {}
        for w, wall in enumerate(self.walls):
            for o, op in enumerate(wall.openings):
                if op.name is not None:
                    names.append(op.name)
                    openings[op.name] = f"walls.{w}.openings.{o}"
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(
                f"names of victims, openings, QR sheets and decoys must be unique: {dup}"
            )
        used: dict[str, str] = {}
        for i, v in enumerate(self.victims):
            if v.hole is None:
                continue
            if v.hole not in openings:
                raise ValueError(
                    f"victims.{i}.hole = {v.hole!r}: no opening of that name; named openings: "
                    f"{', '.join(sorted(openings)) or '(none)'}"
                )
            if v.hole in used:
                raise ValueError(f"victims.{i}.hole = {v.hole!r}: used by {used[v.hole]} already")
            used[v.hole] = v.name
        return self


# ------------------------------------------------------------------------- ground truth


@dataclass(frozen=True)
class TruthFeature:
    """A feature the detectors should find: its place, facing, size and text."""

    id: str
    sim_type: str
    feature_type: str
    position: tuple[Number, Number, Number]
    normal: tuple[Number, Number, Number] | None
    radius: Number
    text: str | None = None


@dataclass
class Thing:
    """A ground-truth object (victim, hole, QR sheet) or a decoy, and its features."""

    index: Integer
    name: str
    kind: str  # victim | opening | qr_sheet | decoy
    object_type: str | None  # None for decoys
    position: tuple[Number, Number, Number]
    features: list[TruthFeature] = field(default_factory=list)

    @property
    def is_object(self) -> bool:
        """Whether it is a ground-truth object (decoys are not)."""
        return self.object_type is not None


# ------------------------------------------------------------------------- geometry

_UP = np.array([0.0, 0.0, 1.0])


def _dir(yaw_deg: float) -> np.ndarray:
    y = math.radians(yaw_deg)
    return np.array([math.cos(y), math.sin(y), 0.0])


def _upright(centre: np.ndarray, normal: np.ndarray, width: float, height: float):
    """corner, a, b of a vertical rectangle facing ``normal`` (texture upright from the front)."""
    right = np.cross(-normal, _UP)
    a = right * width
    b = -_UP * height
    corner = centre - a / 2 - b / 2
    return corner, a, b


#: The box behind an opening is this much wider and higher than the opening.
_RECESS_SCALE = 1.8


def _same_segment(p: tuple[Vec2, Vec2], q: tuple[Vec2, Vec2], tol: float = 0.01) -> bool:
    (a, b), (c, d) = p, q
    return (math.dist(a, c) < tol and math.dist(b, d) < tol) or (
        math.dist(a, d) < tol and math.dist(b, c) < tol
    )


def _mask_circle_rect(
    mask: np.ndarray, cs: Number, cw: Number, ws: Number, ww: Number, shape: str, value: Integer
) -> None:
    """Mark an opening (centre cs, cw and size ws, ww in texture units 0..1) in ``mask``."""
    mh, mw = mask.shape
    rows = (np.arange(mh) + 0.5) / mh
    cols = (np.arange(mw) + 0.5) / mw
    if shape == "rect":
        r = np.abs(rows - cw) <= ww / 2
        c = np.abs(cols - cs) <= ws / 2
        mask[np.ix_(r, c)] = value
    else:
        rr, cc = np.meshgrid(rows, cols, indexing="ij")
        inside = ((rr - cw) / (ww / 2)) ** 2 + ((cc - cs) / (ws / 2)) ** 2 <= 1.0
        mask[inside] = value


class Arena:
    """The surfaces of an arena at any instant, and its ground truth.

    Args:
        spec: The ``arena:`` section.
        bounds: (x_min, y_min, x_max, y_max) of the floor (the map's bounds).
        map_walls: The 2D map's wall segments (start, end), extruded when
            ``walls_from_map`` is set.
        sim_types: The scenario's simulated feature types: name → config type.

    Raises:
        ScenarioError: an unknown texture or face, a feature type the scenario
            does not declare (naming the arena key).
    """

    def __init__(
        self,
        spec: ArenaSpec,
        bounds: tuple[float, float, float, float],
        map_walls: list[tuple[Vec2, Vec2]] = (),  # type: ignore[assignment]
        sim_types: dict[str, str] | None = None,
        source: str = "<scenario>",
    ) -> None:
        self.spec = spec
        self.bounds = bounds
        self.source = source
        self.sim_types = dict(sim_types or {})
        self.things: list[Thing] = []
        self.static: list[Surface] = []
        self._dynamic: list[tuple[int, VictimSpec | DecoySpec]] = []
        self._openings: dict[str, tuple[int, np.ndarray, np.ndarray]] = {}
        self.opening_owner: dict[int, int] = {}
        walls = list(spec.walls)
        if spec.walls_from_map is not None:
            # A map wall the arena describes itself (with its openings) is not extruded.
            own = [(w.start, w.end) for w in spec.walls]
            walls += [
                Wall3DSpec(start=s, end=e, height=spec.walls_from_map, texture=spec.wall_texture)
                for s, e in map_walls
                if not any(_same_segment((s, e), o) for o in own)
            ]
        self.walls = walls
        self._build_structure()
        for i, v in enumerate(spec.victims):
            self._add_victim(i, v)
        for i, q in enumerate(spec.qr_sheets):
            self._add_sheet(i, q)
        for i, d in enumerate(spec.decoys):
            self._add_decoy(i, d)

    # ------------------------------------------------------------ helpers
    def _sim(self, config_type: str, given: str | None, where: str) -> str:
        """The simulated feature type of a true feature (for the tables).

        ``given`` must be one of the scenario's ``feature_types`` of that config
        type; without it, the first such type, else the config type's name.
        """
        from ..errors import ScenarioError

        if given is None:
            for name, ctype in self.sim_types.items():
                if ctype == config_type:
                    return name
            return config_type
        if given not in self.sim_types:
            raise ScenarioError(
                f"{self.source}: {where}: simulated feature type {given!r} is not in "
                f"feature_types ({', '.join(self.sim_types)})"
            )
        if self.sim_types[given] != config_type:
            raise ScenarioError(
                f"{self.source}: {where}: feature_types.{given} is of type "
                f"{self.sim_types[given]!r}, not {config_type!r}"
            )
        return given

    def _thing(self, name: str, kind: str, object_type: str | None, position) -> Thing:
        thing = Thing(len(self.things), name, kind, object_type, tuple(map(float, position)))
        self.things.append(thing)
        return thing

    def _feature(
        self, thing: Thing, config_type: str, sim: str | None, where: str, position,
        normal, radius: float, text: str | None = None,
    ) -> None:
        thing.features.append(
            TruthFeature(
                id=f"{thing.name}/{config_type}/{len(thing.features)}",
                sim_type=self._sim(config_type, sim, where),
                feature_type=config_type,
                position=tuple(float(c) for c in position),  # type: ignore[arg-type]
                normal=None if normal is None else tuple(float(c) for c in normal),  # type: ignore[arg-type]
                radius=float(radius),
                text=text,
            )
        )

    # ------------------------------------------------------------ structure
    def _build_structure(self) -> None:
        spec = self.spec
        x0, y0, x1, y1 = self.bounds
        floor_tex = surface_texture(spec.floor_texture)
        self.static.append(
            Surface(
                corner=np.array([x0, y1, 0.0]), a=np.array([x1 - x0, 0.0, 0.0]),
                b=np.array([0.0, y0 - y1, 0.0]), texture=floor_tex, tile_m=1.0,
                temperature_c=spec.ambient_c, part="floor",
            )
        )
        if spec.ceiling is not None:
            self.static.append(
                Surface(
                    corner=np.array([x0, y0, spec.ceiling]), a=np.array([x1 - x0, 0.0, 0.0]),
                    b=np.array([0.0, y1 - y0, 0.0]), texture=surface_texture("plain"),
                    temperature_c=spec.ambient_c, part="ceiling",
                )
            )
        next_opening = 1
        for w, wall in enumerate(self.walls):
            start = np.array([*wall.start, 0.0])
            end = np.array([*wall.end, 0.0])
            along = end - start
            length = float(np.linalg.norm(along))
            along /= length
            normal = np.array([-along[1], along[0], 0.0])
            if wall.front == "right":
                normal = -normal
            centre = (start + end) / 2 + _UP * (wall.base + wall.height / 2)
            corner, a, b = _upright(centre, normal, length, wall.height)
            mask = None
            if wall.openings:
                res = 0.01
                mask = np.zeros(
                    (max(1, math.ceil(wall.height / res)), max(1, math.ceil(length / res))),
                    np.int32,
                )
            for o, op in enumerate(wall.openings):
                ow, oh = op.size
                p = start + along * op.at + _UP * op.z
                cs = float((p - corner) @ a) / float(a @ a)
                cw = float((p - corner) @ b) / float(b @ b)
                assert mask is not None
                _mask_circle_rect(mask, cs, cw, ow / length, oh / wall.height, op.shape,
                                  next_opening)
                self._add_opening(w, o, wall, op, p, normal, next_opening)
                next_opening += 1
            self.static.append(
                Surface(
                    corner=corner, a=a, b=b, texture=surface_texture(wall.texture),
                    tile_m=wall.tile_m, temperature_c=spec.ambient_c, mask=mask, part="wall",
                )
            )
        for box in spec.boxes:
            self._add_box(box)
        for ramp in spec.ramps:
            s = np.array([*ramp.start, 0.0])
            e = np.array([*ramp.end, ramp.rise])
            up_slope = e - s
            side = np.cross(_UP, up_slope)
            side = side / np.linalg.norm(side) * ramp.width
            self.static.append(
                Surface(
                    corner=s - side / 2, a=side, b=up_slope,
                    texture=surface_texture(ramp.texture), tile_m=ramp.tile_m,
                    temperature_c=spec.ambient_c, part="ramp",
                )
            )

    def _add_opening(
        self, w: int, o: int, wall: Wall3DSpec, op: OpeningSpec, p: np.ndarray,
        normal: np.ndarray, opening_id: int,
    ) -> None:
        ow, oh = op.size
        where = f"arena.walls.{w}.openings.{o}"
        back = -normal
        if op.recess_m is not None:  # a box behind the opening, wider than it (a box in the wall)
            depth = op.recess_m
            dark = (wood_grain((64, 64), seed=7 + opening_id) * 0.6).astype(np.uint8)
            bw, bh = ow * _RECESS_SCALE, oh * _RECESS_SCALE
            c, a, b = _upright(p + back * depth, normal, bw, bh)
            self.static.append(Surface(c, a, b, texture=dark, temperature_c=self.spec.ambient_c,
                                       part="recess"))
            right = a / np.linalg.norm(a)
            for sign in (-1.0, 1.0):  # the box's sides
                edge = p + right * sign * bw / 2 + _UP * bh / 2
                self.static.append(
                    Surface(edge + back * 0.001, back * depth, -_UP * bh, texture=dark,
                            temperature_c=self.spec.ambient_c, part="recess")
                )
                edge = p + _UP * sign * bh / 2 - right * bw / 2
                self.static.append(
                    Surface(edge + back * 0.001, back * depth, right * bw, texture=dark,
                            temperature_c=self.spec.ambient_c, part="recess")
                )
        if op.name is None:
            return
        self._openings[op.name] = (opening_id, p, normal)
        heat_at = None
        if op.heat_c is not None:
            depth = op.recess_m if op.recess_m is not None else 0.1
            heat_at = p + back * (depth - 0.01)
            # The heating pad at the back, a little larger than the opening (seen around a doll).
            c, a, b = _upright(heat_at, normal, ow * 1.2, oh * 1.2)
        otype = op.type or ("heated_hole" if op.heat_c is not None else "hole")
        thing = self._thing(op.name, "opening", otype, p)
        self.opening_owner[opening_id] = thing.index
        self._feature(thing, "hole", op.features.get("hole"), where, p, normal, max(ow, oh) / 2)
        if heat_at is not None:
            self.static.append(
                Surface(c, a, b, color=(40, 40, 160), temperature_c=float(op.heat_c),
                        owner=thing.index, part="heating pad")
            )
            self._feature(thing, "heat", op.features.get("heat"), where, heat_at, normal,
                          max(ow, oh) / 2)

    def _add_box(self, box: BoxSpec) -> None:
        lo, hi = np.array(box.min, float), np.array(box.max, float)
        tex = surface_texture(box.texture)
        sx, sy, sz = hi - lo
        ex, ey, ez = np.array([sx, 0, 0.0]), np.array([0, sy, 0.0]), np.array([0, 0, sz])
        sides = {
            "-x": (lo, ey, ez),
            "+x": (lo + ex, ey, ez),
            "-y": (lo, ex, ez),
            "+y": (lo + ey, ex, ez),
            "bottom": (lo, ex, ey),
            "top": (lo + ez, ex, ey),
        }
        for name, (corner, a, b) in sides.items():
            if name in box.open:
                continue
            self.static.append(
                Surface(corner, a, b, texture=tex, tile_m=box.tile_m,
                        temperature_c=self.spec.ambient_c, part=f"box {name}")
            )

    # ------------------------------------------------------------ things
    def _add_victim(self, i: int, v: VictimSpec) -> None:
        where = f"arena.victims.{i}"
        thing = self._thing(v.name, "victim", v.type, v.position)
        texture = face_texture(v.face_name)
        normal = _dir(v.yaw_deg)
        head_h = v.face_m / ASTRONAUT_FACE_FRACTION
        head_w = head_h * texture.shape[1] / texture.shape[0]
        centre = np.array(v.position, float)
        skin, body = v.temperatures
        ambient = self.spec.ambient_c
        corner, a, b = _upright(centre, normal, head_w, head_h)
        self.static.append(
            Surface(corner, a, b, texture=texture,
                    temperature_c=ambient if skin is None else skin, owner=thing.index,
                    part="head")
        )
        self._feature(thing, "face", v.features.get("face"), where, centre, normal, v.face_m / 2)
        warm: list[tuple[np.ndarray, float, float]] = []
        if skin is not None:
            warm.append((centre, head_w, head_h))
        if v.body:
            scale = 1.0 if v.kind == "person" else 0.4
            bw, bh = 0.42 * scale, 0.55 * scale
            torso = centre - _UP * (head_h / 2 + bh / 2) - normal * 0.02
            corner, a, b = _upright(torso, normal, bw, bh)
            self.static.append(
                Surface(corner, a, b, color=v.clothing_bgr,
                        temperature_c=ambient if body is None else body, owner=thing.index,
                        part="torso")
            )
            if body is not None:
                warm.append((torso, bw, bh))
        if v.limb_motion is not None:
            self._dynamic.append((thing.index, v))
        if warm:
            areas = np.array([w * h for _, w, h in warm])
            pos = sum(p * a for (p, _, _), a in zip(warm, areas, strict=True)) / areas.sum()
            top = max(p[2] + h / 2 for p, _, h in warm)
            bottom = min(p[2] - h / 2 for p, _, h in warm)
            width = max(w for _, w, _ in warm)
            self._feature(thing, "heat", v.features.get("heat"), where, pos, normal,
                          max(top - bottom, width) / 2)
        if v.hole is not None:
            _, p, n = self._openings[v.hole]
            thing_of_hole = next(t for t in self.things if t.name == v.hole)
            # The hole belongs to the victim seen through it (6.1: a victim inside a hole).
            for f in thing_of_hole.features:
                thing.features.append(
                    TruthFeature(
                        id=f"{thing.name}/{f.feature_type}/{len(thing.features)}",
                        sim_type=f.sim_type, feature_type=f.feature_type, position=f.position,
                        normal=f.normal, radius=f.radius, text=f.text,
                    )
                )
            thing_of_hole.object_type = None  # now part of the victim, not an object itself
            thing.position = tuple(  # type: ignore[assignment]
                float(c) for c in np.mean([f.position for f in thing.features], axis=0)
            )
            thing_of_hole.features = []
            for k, owner in self.opening_owner.items():
                if owner == thing_of_hole.index:
                    self.opening_owner[k] = thing.index
            for s in self.static:
                if s.owner == thing_of_hole.index:
                    s.owner = thing.index

    def _limb(self, v: VictimSpec, owner: int, t: float) -> Surface:
        normal = _dir(v.yaw_deg)
        right = np.cross(-normal, _UP)
        m = v.limb_motion
        assert m is not None
        scale = 1.0 if v.kind == "person" else 0.4
        head_h = v.face_m / ASTRONAUT_FACE_FRACTION
        lift = m.amplitude_m * math.sin(2 * math.pi * m.frequency_hz * t)
        centre = (
            np.array(v.position, float) + right * 0.3 * scale
            - _UP * (head_h / 2 + 0.25 * scale - lift) + normal * 0.03
        )
        corner, a, b = _upright(centre, normal, 0.09 * scale, 0.45 * scale)
        skin = v.temperatures[0]
        return Surface(corner, a, b, color=(120, 150, 200),
                       temperature_c=self.spec.ambient_c if skin is None else skin,
                       owner=owner, part="arm")

    def _add_sheet(self, i: int, q: QrSheetSpec) -> None:
        where = f"arena.qr_sheets.{i}"
        thing = self._thing(q.name, "qr_sheet", q.type, q.position)
        normal = _dir(q.yaw_deg)
        right = np.cross(-normal, _UP)
        centre = np.array(q.position, float)
        corner, a, b = _upright(centre, normal, *q.size)
        self.static.append(
            Surface(corner, a, b, color=(235, 235, 235), temperature_c=self.spec.ambient_c,
                    owner=thing.index, part="sheet")
        )
        for k, code in enumerate(q.codes):
            text = code.text or f"{q.name}/{k}"
            tex = qr_texture(text)
            c = centre + right * code.offset[0] + _UP * code.offset[1] + normal * 0.002
            side = code.size_m * tex.shape[0] / (tex.shape[0] - 8 * 4)  # with the quiet zone
            corner, a, b = _upright(c, normal, side, side)
            self.static.append(
                Surface(corner, a, b, texture=tex, temperature_c=self.spec.ambient_c,
                        owner=thing.index, part=f"qr {k}")
            )
            self._feature(thing, "qr", code.feature, f"{where}.codes.{k}", c, normal,
                          code.size_m / 2, text=text)

    def _add_decoy(self, i: int, d: DecoySpec) -> None:
        where = f"arena.decoys.{i}"
        thing = self._thing(d.name, "decoy", None, d.position)
        normal = _dir(d.yaw_deg)
        centre = np.array(d.position, float)
        w, h = d.extent
        ambient = self.spec.ambient_c
        self._feature(thing, d.feature_type, d.feature, where, centre, normal, max(w, h) / 2)
        if d.kind == "curtain":
            self._dynamic.append((thing.index, d))
            return
        corner, a, b = _upright(centre + normal * 0.003, normal, w, h)
        kw: dict = {"owner": thing.index, "part": d.kind, "temperature_c": ambient}
        if d.kind == "wood_face":
            kw["texture"] = wood_grain((256, 256), seed=11 + i, face=True)
        elif d.kind == "poster":
            import cv2

            from .textures import _skimage

            kw["texture"] = cv2.cvtColor(_skimage().astronaut(), cv2.COLOR_RGB2BGR)
        elif d.kind == "radiator":
            stripes = np.full((40, 60, 3), 200, np.uint8)
            stripes[:, ::6] = 150
            kw["texture"] = stripes
        elif d.kind == "warm_reflection":
            kw["layers"] = THERMAL
        elif d.kind == "engine":
            kw["color"] = (60, 60, 70)  # a dark engine block
        elif d.kind == "pipe":
            kw["color"] = (140, 140, 150)
        elif d.kind == "sunlit_rubble":
            kw["texture"] = wood_grain((64, 64), seed=31 + i, face=False)
        if d.kind in _DECOY_TEMPERATURE:
            kw["temperature_c"] = (
                _DECOY_TEMPERATURE[d.kind] if d.temperature_c is None else d.temperature_c
            )
        elif d.kind == "dark_corner":
            kw["color"] = (12, 12, 12)
            kw["depth_valid"] = False
        self.static.append(Surface(corner, a, b, **kw))

    def _curtain(self, d: DecoySpec, owner: int, t: float) -> Surface:
        m = d.motion or MotionSpec()
        normal = _dir(d.yaw_deg)
        sway = m.amplitude_m * math.sin(2 * math.pi * m.frequency_hz * t)
        corner, a, b = _upright(np.array(d.position, float) + normal * sway, normal, *d.extent)
        stripes = _CURTAIN
        return Surface(corner, a, b, texture=stripes, tile_m=0.4,
                       temperature_c=self.spec.ambient_c if d.temperature_c is None
                       else d.temperature_c, owner=owner, part="curtain",
                       layers=VISIBLE | THERMAL)

    # ------------------------------------------------------------ instants
    @property
    def is_static(self) -> bool:
        """Whether nothing moves (the scene can be packed once)."""
        return not self._dynamic

    def surfaces(self, t: float) -> list[Surface]:
        """All surfaces at time ``t`` (moving arms and curtains in their place)."""
        out = list(self.static)
        for owner, spec in self._dynamic:
            if isinstance(spec, VictimSpec):
                out.append(self._limb(spec, owner, t))
            else:
                out.append(self._curtain(spec, owner, t))
        return out

    def objects(self) -> list[Thing]:
        """The ground-truth objects (victims, named openings not in a victim, QR sheets)."""
        return [t for t in self.things if t.is_object]

    def decoys(self) -> list[Thing]:
        """The decoys (their features are persistent false features)."""
        return [t for t in self.things if t.kind == "decoy"]

    def map_segments(self) -> list[tuple[Vec2, Vec2, float]]:
        """(start, end, thickness) of every wall and box side that belongs in the 2D map."""
        segs: list[tuple[Vec2, Vec2, float]] = []
        for wall in self.walls:
            if wall.in_map:
                segs.append((wall.start, wall.end, wall.thickness))
        for box in self.spec.boxes:
            if not box.in_map:
                continue
            (x0, y0, _), (x1, y1, _) = box.min, box.max
            corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
            for k in range(4):
                segs.append((corners[k], corners[(k + 1) % 4], 0.02))
        return segs


_CURTAIN = np.zeros((32, 32, 3), np.uint8)
_CURTAIN[:] = (60, 60, 150)
_CURTAIN[:, ::8] = (90, 90, 190)
