"""Random arenas: ``victimfusion sim generate --seed N`` (beyond the thesis' three tests).

The built-in scenarios were placed to reproduce the thesis' tables; a world
model tuned on them may have learnt their layout. :func:`generate_scenario`
draws a new arena from a seed, with the harder simulator of this project:

* **layout**: 2-4 rooms in a row (3-4 m wide, 4.5-6.5 m deep), each wall
  between two rooms with a 1 m door at a random place; the robot visits
  every room, turning on the spot in its middle to look at all four walls;
* **objects** on the walls, facing into the room: adult victims (face and
  body heat), dolls with heating pads, victims in holes (face, heat, hole),
  moving victims (with motion), dolls without heat (``face``), heated holes
  near victims, holes and QR sheets;
* **decoys** (persistent false features): faces in the wood grain and
  posters (faces, some beside holes and heat sources), radiators and heat
  reflected on walls beside victims, dark corners (holes), curtains and
  fans (motion);
* **sensors as in Table 6.15 and 6.3**: detection probability falls off
  with the view angle (hole and QR code drop to nearly 0 at 45 degrees) and
  with distance; every sensor has a small position bias besides its noise.

The result is a scenario mapping (YAML-ready) that :func:`scenario_from_mapping`
validates; the same seed gives the same arena.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np

from .scenario import Scenario, scenario_from_mapping

__all__ = ["generate_mapping", "generate_scenario"]

# Table 6.15 relative to the frontal (90 degree) rate, and a grazing limit below 45.
FACE_ANGLE = {20.0: 0.0, 35.0: 0.6, 45.0: 0.89, 60.0: 0.97, 75.0: 0.95, 90.0: 1.0}
HOLE_ANGLE = {40.0: 0.0, 45.0: 0.01, 60.0: 0.72, 75.0: 1.0, 90.0: 1.0}
QR_ANGLE = {45.0: 0.0, 60.0: 0.97, 75.0: 0.95, 90.0: 1.0}
# Farther means fewer pixels: the Haar cascade and the QR decoder lose small targets.
FACE_RANGE = {2.5: 1.0, 4.0: 0.6}
HOLE_RANGE = {3.0: 1.0, 4.0: 0.7}
QR_RANGE = {2.0: 1.0, 3.5: 0.5}
# Sigma per detector from Table 6.11 (moving-robot test).
FACE_SIGMA = [0.066356, 0.044867, 0.032872]
HEAT_SIGMA = [0.047901, 0.021553, 0.024331]
HOLE_SIGMA = [0.021715, 0.021705, 0.028039]
QR_SIGMA = [0.029344, 0.019791, 0.014583]


# Physical attributes (FeatureBatch's optional fields): face height in metres, blob
# temperature in C. An adult's face 0.2 m, a doll's 0.12 m; skin through clothes
# 28-38 C, a heating pad in a hole 40-45 C; decoys below.
ADULT_FACE_M, DOLL_FACE_M = 0.20, 0.12


def _face(
    p: float, radius: float = 0.07, offset=(0.0, 0.0, 0.0), size_m: float = ADULT_FACE_M
) -> dict[str, Any]:
    return {
        "feature": "face", "probability": p, "radius": radius, "offset": list(offset),
        "sigma": FACE_SIGMA, "radius_sigma": 0.003,
        "angle_rates": FACE_ANGLE, "range_rates": FACE_RANGE,
        "size_m": size_m, "size_sigma": 0.12 * size_m,
    }  # fmt: skip


def _heat(
    p: float, radius: float = 0.1, offset=(0.0, 0.0, 0.0), temperature_c: float = 33.0
) -> dict[str, Any]:
    return {
        "feature": "heat", "probability": p, "radius": radius, "offset": list(offset),
        "sigma": HEAT_SIGMA, "radius_sigma": 0.028,
        "temperature_c": temperature_c, "temperature_sigma": 1.5,
    }  # fmt: skip


def _hole(p: float, radius: float = 0.12) -> dict[str, Any]:
    return {
        "feature": "hole", "probability": p, "radius": radius, "sigma": HOLE_SIGMA,
        "radius_sigma": 0.006, "angle_rates": HOLE_ANGLE, "range_rates": HOLE_RANGE,
    }  # fmt: skip


def _motion(p: float) -> dict[str, Any]:
    return {
        "feature": "motion", "probability": p, "radius": 0.2, "offset": [0.0, 0.0, -0.1],
        "sigma": [0.08, 0.08, 0.08], "radius_sigma": 0.05,
    }  # fmt: skip


# Object offsets are in the object's frame: +x points into the wall (away from the viewer);
# objects stand 0.12 m in front of the wall's centre line (walls are 0.1 m thick).
OBJECT_TYPES: dict[str, dict[str, Any]] = {
    "adult": {"type": "victim", "features": [_face(0.75), _heat(0.85, 0.15, (0.0, 0.0, -0.2))]},
    "doll": {
        "type": "victim",
        "features": [_face(0.75, 0.05, size_m=DOLL_FACE_M), _heat(0.85, 0.1, (0.0, 0.0, -0.1))],
    },
    "victim_in_hole": {
        "type": "victim",
        "features": [_face(0.7, 0.07, (0.0, 0.0, 0.04)), _heat(0.85, temperature_c=36.0),
                     _hole(0.7)],
    },
    "moving_victim": {
        "type": "victim",
        "features": [_face(0.6), _heat(0.85, 0.15, (0.0, 0.0, -0.2)), _motion(0.5)],
    },
    "cold_doll": {"type": "face", "features": [_face(0.75, 0.05, size_m=DOLL_FACE_M)]},
    "heated_hole": {
        "type": "heated_hole",
        "features": [_hole(0.7), _heat(0.85, 0.1, temperature_c=42.0)],
    },
    "hole": {"type": "hole", "features": [_hole(0.7)]},
    "qr_sheet": {
        "type": "qr_code",
        "features": [
            {
                "feature": "qr", "probability": 0.69, "radius": 0.06, "sigma": QR_SIGMA,
                "radius_sigma": 0.0023, "angle_rates": QR_ANGLE, "range_rates": QR_RANGE,
            }  # fmt: skip
        ],
    },
}


# The decoys' attributes: a radiator at 60 C; body heat reflected on a wall, cooler
# than the body but in its band; a poster's printed face larger than life; a face in
# the wood grain of any size, often a face's.
RADIATOR = {"temperature_c": 60.0, "temperature_sigma": 3.0}
REFLECTION = {"temperature_c": 30.0, "temperature_sigma": 1.5}
POSTER = {"size_m": 0.45, "size_sigma": 0.05}
WOOD_GRAIN = {"size_m": 0.22, "size_sigma": 0.08}


class _Room:
    def __init__(self, x0: float, x1: float, depth: float) -> None:
        self.x0, self.x1, self.depth = x0, x1, depth

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2.0, self.depth / 2.0)

    def wall_place(
        self, rng: np.random.Generator, doors: list[tuple[float, float]], inset: float = 0.12
    ) -> tuple[float, float, float]:
        """A random place on one of the room's walls, ``inset`` into the room, and its facing.

        Returns:
            (x, y, facing_deg): facing into the room.
        """
        for _ in range(100):
            side = int(rng.integers(4))
            if side == 0:  # south wall, facing north
                x, y, facing = rng.uniform(self.x0 + 0.4, self.x1 - 0.4), inset, 90.0
            elif side == 1:  # north wall
                x, y, facing = rng.uniform(self.x0 + 0.4, self.x1 - 0.4), self.depth - inset, -90.0
            elif side == 2:  # west wall, facing east
                x, y, facing = self.x0 + inset, rng.uniform(0.4, self.depth - 0.4), 0.0
            else:  # east wall
                x, y, facing = self.x1 - inset, rng.uniform(0.4, self.depth - 0.4), 180.0
            if all(not (abs(x - dx) < 0.3 and dy - 0.2 < y < dy + 1.2) for dx, dy in doors):
                return float(x), float(y), facing
        raise RuntimeError("no wall place found")  # pragma: no cover - rooms are large


def generate_mapping(seed: int) -> dict[str, Any]:
    """A random arena as a scenario mapping (see the module docstring)."""
    rng = np.random.default_rng([7919, int(seed)])
    n_rooms = int(rng.integers(2, 5))
    depth = round(float(rng.uniform(4.5, 6.5)), 2)
    widths = [round(float(rng.uniform(3.0, 4.0)), 2) for _ in range(n_rooms)]
    edges = np.concatenate([[0.0], np.cumsum(widths)]).tolist()
    width = edges[-1]
    rooms = [_Room(edges[i], edges[i + 1], depth) for i in range(n_rooms)]
    walls = [
        {"start": [0.0, 0.0], "end": [width, 0.0]},
        {"start": [width, 0.0], "end": [width, depth]},
        {"start": [width, depth], "end": [0.0, depth]},
        {"start": [0.0, depth], "end": [0.0, 0.0]},
    ]
    doors: list[tuple[float, float]] = []  # (wall x, door's lower y)
    for x in edges[1:-1]:
        y = round(float(rng.uniform(0.8, depth - 1.8)), 2)
        doors.append((x, y))
        walls.append({"start": [x, 0.0], "end": [x, y]})
        walls.append({"start": [x, y + 1.0], "end": [x, depth]})

    objects: list[dict[str, Any]] = []
    decoys: list[dict[str, Any]] = []
    taken: list[tuple[float, float]] = []

    def free(x: float, y: float, gap: float = 0.8) -> bool:
        return all(math.dist((x, y), t) >= gap for t in taken)

    def place(room: _Room, gap: float = 0.8) -> tuple[float, float, float]:
        for _ in range(200):
            x, y, facing = room.wall_place(rng, doors)
            if free(x, y, gap):
                taken.append((x, y))
                return x, y, facing
        x, y, facing = room.wall_place(rng, doors)
        taken.append((x, y))
        return x, y, facing

    def beside(x: float, y: float, facing: float, lo: float, hi: float) -> tuple[float, float]:
        """A place along the same wall, lo..hi metres away."""
        d = float(rng.uniform(lo, hi)) * (1 if rng.random() < 0.5 else -1)
        a = math.radians(facing + 90.0)
        return x + d * math.cos(a), y + d * math.sin(a)

    def add(kind: str, name: str, x: float, y: float, facing: float, z: float) -> None:
        objects.append(
            {
                "name": name,
                "type": kind,
                "position": [round(x, 3), round(y, 3), round(z, 2)],
                "yaw_deg": facing + 180.0,  # +x of the object into the wall
                "facing_deg": facing,
            }
        )

    def decoy(name, feature, x, y, z, p, radius, facing=None, attributes=None, **rates) -> None:
        d = {
            "name": name, "feature": feature, "position": [round(x, 3), round(y, 3), round(z, 2)],
            "probability": round(p, 2), "radius": radius, "sigma": [0.03, 0.03, 0.03],
            "radius_sigma": 0.005,
        }  # fmt: skip
        if facing is not None:
            d["facing_deg"] = facing
        d.update(rates)
        d.update(attributes or {})
        decoys.append(d)

    counts: dict[str, int] = {}

    def name_of(label: str) -> str:
        counts[label] = counts.get(label, 0) + 1
        return f"{label} {counts[label]}"

    has_motion = False
    for room in rooms:
        victims = int(rng.integers(0, 3))
        for _ in range(victims):
            kind = str(rng.choice(["adult", "doll", "victim_in_hole", "moving_victim"]))
            has_motion |= kind == "moving_victim"
            x, y, facing = place(room)
            add(kind, name_of("Person"), x, y, facing, float(rng.uniform(0.2, 0.6)))
            if rng.random() < 0.35:  # a heated hole near the victim (Figure 4.18)
                hx, hy = beside(x, y, facing, 0.5, 0.8)
                inside = room.x0 + 0.2 < hx < room.x1 - 0.2 and 0.2 < hy < depth - 0.2
                if inside and free(hx, hy, 0.45):
                    taken.append((hx, hy))
                    add("heated_hole", name_of("Heated Hole"), hx, hy, facing, 0.35)
            if rng.random() < 0.3:  # body heat reflected on the wall beside the victim
                rx, ry = beside(x, y, facing, 0.6, 1.0)
                decoy("heat reflection", "heat", rx, ry, 0.6, rng.uniform(0.3, 0.6), 0.15,
                      attributes=REFLECTION)  # fmt: skip
        for kind, label, n_max in (
            ("hole", "Hole", 2),
            ("qr_sheet", "QR Code Sheet", 2),
            ("cold_doll", "Face", 1),
            ("heated_hole", "Heated Hole", 1),
        ):
            for _ in range(int(rng.integers(0, n_max + 1))):
                x, y, facing = place(room)
                z = float(rng.uniform(0.2, 0.6))
                add(kind, name_of(label), x, y, facing, z)
                if kind in ("hole", "heated_hole") and rng.random() < 0.4:
                    # a face in the wood grain beside a hole or a heat source
                    fx, fy = beside(x, y, facing, 0.25, 0.45)
                    decoy("wood grain", "face", fx, fy, z + 0.2, rng.uniform(0.3, 0.45), 0.07,
                          facing, WOOD_GRAIN, angle_rates=FACE_ANGLE)  # fmt: skip
        # decoys of their own
        if rng.random() < 0.5:
            x, y, facing = place(room, 0.6)
            decoy("poster", "face", x, y, float(rng.uniform(0.8, 1.4)), rng.uniform(0.3, 0.5),
                  0.09, facing, POSTER, angle_rates=FACE_ANGLE)  # fmt: skip
        if rng.random() < 0.4:
            x, y, facing = place(room, 0.6)
            decoy("radiator", "heat", x, y, 0.4, rng.uniform(0.8, 1.0), 0.25, attributes=RADIATOR)
        if rng.random() < 0.4:
            cx = room.x0 + 0.1 if rng.random() < 0.5 else room.x1 - 0.1
            cy = 0.1 if rng.random() < 0.5 else depth - 0.1
            if free(cx, cy, 0.6):
                decoy("dark corner", "hole", cx, cy, 0.15, rng.uniform(0.3, 0.5), 0.12)
        if rng.random() < 0.3:
            x, y, facing = place(room, 0.6)
            decoy(str(rng.choice(["curtain", "fan"])), "motion", x, y, 0.8,
                  rng.uniform(0.2, 0.5), 0.25)  # fmt: skip
            has_motion = True

    # The robot: into each room's middle, turn on the spot to look at every wall.
    waypoints: list[dict[str, Any]] = []
    for i, room in enumerate(rooms):
        cx, cy = room.centre
        if i > 0:
            dx, dy = doors[i - 1]
            waypoints.append({"position": [round(dx - 0.6, 2), round(dy + 0.5, 2)], "speed": 0.3})
            waypoints.append({"position": [round(dx + 0.6, 2), round(dy + 0.5, 2)], "speed": 0.3})
        start = float(rng.uniform(0.0, 45.0))
        for k in range(8):  # 8 x 45 degrees with a 57 degree view: every wall is seen
            waypoints.append(
                {
                    "position": [round(cx, 2), round(cy, 2)],
                    "speed": 0.3,
                    "dwell": 4.0,
                    "yaw_deg": round(start + 45.0 * k, 1),
                }
            )
    first = rooms[0].centre

    def bias() -> list[float]:
        return [round(float(b), 3) for b in rng.uniform(-0.03, 0.03, 3)]

    kinect_detectors = ["face", "hole", "qr"] + (["motion"] if has_motion else [])
    feature_types = {
        "face": {"type": "face", "label": "Face"},
        "heat": {"type": "heat", "label": "Heat"},
        "hole": {"type": "hole", "label": "Hole"},
        "qr": {"type": "qr", "label": "QR Code"},
    }
    if has_motion:
        feature_types["motion"] = {"type": "motion", "label": "Motion"}
    object_types = {
        k: copy.deepcopy(v)
        for k, v in OBJECT_TYPES.items()
        if {f["feature"] for f in v["features"]} <= set(feature_types)
    }
    clutter = [
        {"feature": "face", "rate": 0.03, "radius": 0.07, "radius_sigma": 0.01,
         "z_range": [0.1, 1.2]},
        {"feature": "heat", "rate": 0.02, "radius": 0.1, "radius_sigma": 0.03,
         "z_range": [0.0, 1.0]},
        {"feature": "hole", "rate": 0.03, "radius": 0.1, "radius_sigma": 0.03,
         "z_range": [0.05, 0.8]},
    ]  # fmt: skip
    return {
        "name": f"arena-{seed}",
        "description": f"Generated arena (seed {seed}): {n_rooms} rooms, "
        f"{len(objects)} objects, {len(decoys)} decoys",
        "seed": int(seed),
        "map": {"resolution": 0.05, "bounds": [0.0, 0.0, round(width, 2), depth], "walls": walls},
        "feature_types": feature_types,
        "object_types": object_types,
        "objects": objects,
        "false_features": {"persistent": decoys, "clutter": clutter},
        "robots": [
            {
                "name": "robot",
                "position": [round(first[0], 2), round(first[1], 2)],
                "yaw_deg": 0.0,
                "radius": 0.3,
                "waypoints": waypoints,
                "sensors": [
                    {
                        "name": "kinect", "rate_hz": 3.0, "view_distance": 4.0,
                        "view_angle_deg": 57.0, "v_fov_deg": 43.0, "min_range": 0.5,
                        "height": 0.5, "p_seen": 0.7, "p_unseen": 0.4,
                        "p_unseen_by": {"face": 0.45, "qr": 0.48}, "p_seen_by": {"qr": 0.9},
                        "detectors": kinect_detectors, "bias": bias(),
                    },
                    {
                        "name": "thermal", "rate_hz": 10.7, "view_distance": 4.0,
                        "view_angle_deg": 57.0, "v_fov_deg": 43.0, "height": 0.5,
                        "p_seen": 0.7, "p_unseen": 0.4, "detectors": ["heat"], "bias": bias(),
                    },
                ],  # fmt: skip
            }
        ],
    }


def generate_scenario(seed: int) -> Scenario:
    """:func:`generate_mapping` validated as a :class:`Scenario`."""
    return scenario_from_mapping(generate_mapping(seed), source=f"<generated arena {seed}>")
