"""Sites nobody tuned for: ``victimfusion sim generate --site --seed N`` (issue "every victim").

:mod:`victimfusion.sim.generate` draws arenas of the project's kind (rooms,
victims on walls). A site here is drawn the way a collapsed building is met,
in **families**:

* ``rubble``: an open rubble field (8-12 m by 7-9 m, its sides open: the map
  ends there) with short rubble walls;
* ``rooms``: a row of rooms with doors (as the arenas);
* ``corridor`` (held out): a corridor with rooms on both sides. It appears
  only for seeds from :data:`HELD_OUT_SEED` on, and every seed from there on
  is held out of any tuning, whatever its family; figures report them apart.

Victims, drawn per site in the states a real site has (``VICTIM_STATES``):
lying or sitting (face and body heat), unconscious and silent (a faint CO2
plume the sensor smells only from close by, no voice, no motion), calling
(a voice), children (a 0.12 m face found less often), trapped (face hidden:
body heat, CO2 and a voice only), crawling with stops (motion along a path),
and pairs 0.6-0.8 m apart. Decoys: dogs (heat 38 C and motion, no face),
mannequins (a face at room temperature), posters (0.45 m faces), engines and
pipes (60-90 C), sunlit rubble (30 C) and tarps that move. Two robots at
0.3-0.6 m/s with stops, each turning on the spot at its stops; a Kinect
(face, hole, motion), a thermal camera, a CO2 sensor and a microphone pair.

The result is a scenario mapping that
:func:`~victimfusion.sim.scenario.scenario_from_mapping` validates; the same
seed gives the same site. It needs the default profile (co2 and sound).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .generate import FACE_ANGLE, FACE_RANGE, FACE_SIGMA, HEAT_SIGMA, _heat, _motion
from .scenario import Scenario, scenario_from_mapping

__all__ = ["FAMILIES", "HELD_OUT_SEED", "VICTIM_STATES", "generate_site", "site_mapping"]

#: Seeds from here on are held out of any tuning (and alone have the corridor family).
HELD_OUT_SEED = 1000
FAMILIES = ("rubble", "rooms", "corridor")
VICTIM_STATES = (
    "lying", "sitting", "unconscious", "calling", "child", "trapped", "crawling", "pair",
)  # fmt: skip
# A child's face is small: the face detector finds it less often and only nearer.
CHILD_RANGE = {1.5: 1.0, 3.0: 0.5, 3.5: 0.0}


def _face(p: float, size_m: float = 0.2, radius: float = 0.07, rates=None) -> dict[str, Any]:
    return {
        "feature": "face", "probability": p, "radius": radius, "offset": [0.0, 0.0, 0.05],
        "sigma": FACE_SIGMA, "radius_sigma": 0.003, "angle_rates": FACE_ANGLE,
        "range_rates": rates or FACE_RANGE, "size_m": size_m, "size_sigma": 0.1 * size_m,
    }  # fmt: skip


def _victim_type(state: str, rng: np.random.Generator) -> dict[str, Any]:
    """The simulated object type of one victim state (its features and life signs)."""
    body = float(rng.uniform(30.0, 36.0))
    signs: dict[str, Any] = {
        "co2": {"excess_ppm": float(rng.uniform(1200.0, 2500.0)), "decay_length_m": 1.2,
                "rise_time_s": 20.0},
    }  # fmt: skip
    if state in ("calling", "trapped") or (state == "crawling" and rng.random() < 0.5):
        signs["voice"] = {"level_dbfs": float(rng.uniform(-26.0, -18.0)),
                          "call_every_s": float(rng.uniform(4.0, 8.0)), "call_length_s": 1.5}
    if state == "unconscious":
        signs["co2"] = {"excess_ppm": 300.0, "decay_length_m": 0.8, "rise_time_s": 20.0}
    if state == "trapped":
        features = [_heat(0.7, 0.2, (0.0, 0.0, 0.0), temperature_c=body)]
    elif state == "child":
        features = [_face(0.7, 0.12, 0.05, CHILD_RANGE),
                    _heat(0.85, 0.1, (0.0, 0.0, -0.1), temperature_c=body)]
    else:
        p_face = {"lying": 0.6, "sitting": 0.75}.get(state, 0.7)
        features = [_face(p_face), _heat(0.85, 0.15, (0.0, 0.0, -0.2), temperature_c=body)]
    if state == "crawling":
        features.append(_motion(0.5))
    features[-1 if state == "trapped" else 1]["sigma"] = HEAT_SIGMA
    return {"type": "victim", "features": features, "life_signs": signs}


def _walls(family: str, w: float, d: float, rng: np.random.Generator) -> list[dict[str, Any]]:
    """The site's walls: rubble segments, room walls with doors, or a corridor's."""
    walls: list[dict[str, Any]] = []
    if family == "rubble":  # open sides; short rubble walls inside
        for _ in range(int(rng.integers(3, 7))):
            x, y = float(rng.uniform(1.5, w - 1.5)), float(rng.uniform(1.5, d - 1.5))
            a, n = float(rng.uniform(0, math.pi)), float(rng.uniform(0.8, 2.0))
            walls.append({"start": [round(x, 2), round(y, 2)],
                          "end": [round(x + n * math.cos(a), 2), round(y + n * math.sin(a), 2)]})
        return walls
    walls += [
        {"start": [0.0, 0.0], "end": [w, 0.0]}, {"start": [w, 0.0], "end": [w, d]},
        {"start": [w, d], "end": [0.0, d]}, {"start": [0.0, d], "end": [0.0, 0.0]},
    ]  # fmt: skip
    if family == "rooms":
        for x in np.arange(4.0, w - 2.0, 4.0):
            door = float(rng.uniform(1.0, d - 2.0))
            walls.append({"start": [float(x), 0.0], "end": [float(x), round(door, 2)]})
            walls.append({"start": [float(x), round(door + 1.2, 2)], "end": [float(x), d]})
    else:  # corridor along the middle, rooms on both sides with doorways
        for y in (d / 2 - 1.0, d / 2 + 1.0):
            x = 0.0
            while x < w:
                seg = float(rng.uniform(2.0, 4.0))
                walls.append({"start": [round(x, 2), y], "end": [round(min(x + seg, w), 2), y]})
                x += seg + 1.0  # a 1 m doorway
    return walls


def site_mapping(seed: int) -> dict[str, Any]:
    """A random site as a scenario mapping (see the module docstring)."""
    rng = np.random.default_rng([4177, int(seed)])
    held_out = seed >= HELD_OUT_SEED
    family = str(rng.choice(FAMILIES if held_out else FAMILIES[:2]))
    w = round(float(rng.uniform(8.0, 12.0)), 1)
    d = round(float(rng.uniform(7.0, 9.0)), 1)
    walls = _walls(family, w, d, rng)
    segments = [(np.array(x["start"]), np.array(x["end"])) for x in walls]

    def clear(x: float, y: float, gap: float) -> bool:
        p = np.array([x, y])
        for a, b in segments:
            t = np.clip(np.dot(p - a, b - a) / max(np.dot(b - a, b - a), 1e-9), 0.0, 1.0)
            if np.linalg.norm(p - (a + t * (b - a))) < gap:
                return False
        return True

    taken: list[tuple[float, float]] = []

    def spot(gap: float = 1.2) -> tuple[float, float]:
        for _ in range(500):
            x, y = float(rng.uniform(0.8, w - 0.8)), float(rng.uniform(0.8, d - 0.8))
            if clear(x, y, 0.35) and all(math.dist((x, y), t) >= gap for t in taken):
                taken.append((x, y))
                return x, y
        raise RuntimeError("no free spot")  # pragma: no cover - sites are large

    object_types: dict[str, Any] = {}
    objects: list[dict[str, Any]] = []
    states = rng.choice(VICTIM_STATES, size=int(rng.integers(5, 9)))
    for i, state in enumerate(states.tolist()):
        tname = f"{state}_{i}"
        object_types[tname] = _victim_type(state, rng)
        x, y = spot()
        yaw = float(rng.uniform(-180.0, 180.0))
        z = 0.15 if state in ("lying", "trapped", "unconscious", "crawling") else 0.45
        obj: dict[str, Any] = {"name": f"Person {i + 1} ({state})", "type": tname,
                               "position": [round(x, 2), round(y, 2), z], "yaw_deg": yaw}
        if state == "crawling":  # 2-3 m in two legs, stopping between them
            path, here = [], (x, y)
            for _ in range(2):
                a = float(rng.uniform(-math.pi, math.pi))
                nxt = (float(np.clip(here[0] + 1.2 * math.cos(a), 0.8, w - 0.8)),
                       float(np.clip(here[1] + 1.2 * math.sin(a), 0.8, d - 0.8)))
                path += [list(nxt), list(nxt)]  # arrive, then stay (a stop)
                here = nxt
            obj["motion"] = {"kind": "crawling", "path": [[round(c, 2) for c in p] for p in path],
                             "speed": 0.1, "start": float(rng.uniform(10.0, 60.0))}
        objects.append(obj)
        if state == "pair":  # a second person 0.6-0.8 m away
            a, r = float(rng.uniform(-math.pi, math.pi)), float(rng.uniform(0.6, 0.8))
            px, py = x + r * math.cos(a), y + r * math.sin(a)
            if 0.5 < px < w - 0.5 and 0.5 < py < d - 0.5 and clear(px, py, 0.3):
                objects.append({"name": f"Person {i + 1}b (pair)", "type": tname,
                                "position": [round(px, 2), round(py, 2), z], "yaw_deg": yaw})

    decoys: list[dict[str, Any]] = []

    def decoy(name: str, feature: str, p: float, radius: float, z: float, **extra) -> None:
        x, y = spot(1.0)
        decoys.append({"name": name, "feature": feature, "position": [round(x, 2), round(y, 2), z],
                       "probability": round(p, 2), "radius": radius,
                       "sigma": [0.03, 0.03, 0.03], "radius_sigma": 0.005, **extra})
        if name == "dog":  # heat and motion at one place, no face
            decoys.append({**decoys[-1], "feature": "motion", "probability": 0.4,
                           "radius": 0.25, "temperature_c": None, "temperature_sigma": 0.0})

    for _ in range(int(rng.integers(3, 7))):
        kind = str(rng.choice(["dog", "mannequin", "poster", "engine", "pipe", "sunlit", "tarp"]))
        if kind == "dog":
            decoy("dog", "heat", 0.7, 0.2, 0.3, temperature_c=38.5, temperature_sigma=1.0)
        elif kind == "mannequin":
            decoy("mannequin", "face", 0.5, 0.07, 0.5, size_m=0.2, size_sigma=0.02)
        elif kind == "poster":
            decoy("poster", "face", 0.4, 0.09, 1.0, size_m=0.45, size_sigma=0.05)
        elif kind in ("engine", "pipe"):
            t = float(rng.uniform(60.0, 90.0))
            decoy(kind, "heat", 0.9, 0.25 if kind == "engine" else 0.15, 0.4,
                  temperature_c=round(t, 1), temperature_sigma=3.0)
        elif kind == "sunlit":
            decoy("sunlit rubble", "heat", 0.6, 0.25, 0.1, temperature_c=30.0,
                  temperature_sigma=1.5)
        else:
            decoy("tarp", "motion", 0.4, 0.3, 0.6)

    # Two robots: a lawnmower over the site's halves, stopping and turning at each stop.
    robots = []
    xs = np.arange(2.0, w - 1.0, 4.0)
    ys = np.arange(2.0, d - 1.0, 4.0)
    for r in range(2):
        half = xs[r::2] if len(xs) > 1 else xs
        stops = [(float(x), float(y if k % 2 == 0 else y_rev))
                 for k, x in enumerate(half) for y, y_rev in zip(ys, ys[::-1], strict=True)]
        stops = [(x, y) for x, y in stops if clear(x, y, 0.5)] or [(float(xs[0]), float(ys[0]))]
        wps = []
        for x, y in stops:
            speed = round(float(rng.uniform(0.3, 0.6)), 2)
            start_yaw = float(rng.uniform(0.0, 90.0))
            for k in range(4):  # 4 x 90 degrees with a 57 degree view, 2 s each
                wps.append({"position": [round(x, 2), round(y, 2)], "speed": speed,
                            "dwell": 2.0, "yaw_deg": round(start_yaw + 90.0 * k, 1)})
        robots.append(_robot(f"robot{r + 1}", stops[0], wps))
    return {
        "name": f"site-{seed}",
        "description": f"Generated site (seed {seed}, family {family}"
        f"{', held out' if held_out else ''}): {len(objects)} victims, {len(decoys)} decoys",
        "seed": int(seed),
        "map": {"resolution": 0.05, "bounds": [0.0, 0.0, w, d], "walls": walls},
        "feature_types": {"face": {"type": "face"}, "heat": {"type": "heat"},
                          "hole": {"type": "hole"}, "motion": {"type": "motion"}},
        "object_types": object_types,
        "objects": objects,
        "false_features": {"persistent": decoys, "clutter": [
            {"feature": "face", "rate": 0.03, "radius": 0.07, "radius_sigma": 0.01,
             "z_range": [0.1, 1.2]},
            {"feature": "heat", "rate": 0.02, "radius": 0.1, "radius_sigma": 0.03,
             "z_range": [0.0, 1.0]},
        ]},
        "robots": robots,
        "family": family,
        "held_out": held_out,
    }  # fmt: skip


def _robot(name: str, start: tuple[float, float], waypoints: list) -> dict[str, Any]:
    return {
        "name": name, "position": [round(start[0], 2), round(start[1], 2)], "radius": 0.3,
        "waypoints": waypoints,
        "sensors": [
            {"name": f"{name}_kinect", "rate_hz": 3.0, "view_distance": 4.0,
             "view_angle_deg": 57.0, "v_fov_deg": 43.0, "min_range": 0.5, "height": 0.5,
             "p_unseen_by": {"face": 0.45}, "detectors": ["face", "hole", "motion"]},
            {"name": f"{name}_thermal", "rate_hz": 10.0, "view_distance": 4.0,
             "view_angle_deg": 57.0, "v_fov_deg": 43.0, "height": 0.5, "detectors": ["heat"]},
        ],
        "life_sensors": [
            {"name": f"{name}_co2", "kind": "co2", "rate_hz": 2.0, "height": 0.4,
             "ambient_ppm": 450.0, "noise_ppm": 10.0,
             "detector": {"max_range_m": 2.5, "threshold_ppm": 250.0}},
            {"name": f"{name}_mics", "kind": "microphone", "rate_hz": 4.0, "block_s": 0.25,
             "height": 0.4, "mics": [[0.0, 0.15, 0.0], [0.0, -0.15, 0.0]],
             "sample_rate_hz": 8000, "noise_dbfs": -60.0,
             "detector": {"max_range_m": 6.0, "min_radius_m": 0.4}},
        ],
    }  # fmt: skip


def generate_site(seed: int) -> tuple[Scenario, str, bool]:
    """:func:`site_mapping` validated: (scenario, family, held out)."""
    m = site_mapping(seed)
    family, held_out = m.pop("family"), m.pop("held_out")
    return scenario_from_mapping(m, source=f"<generated site {seed}>"), family, held_out
