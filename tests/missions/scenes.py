"""Small scenes of the failure classes of unseen sites (issue: every victim on a site nobody
tuned for), as scenario mappings for :func:`victimfusion.sim.scenario.scenario_from_mapping`.

Each scene is one room, one robot and the sensors the generated sites have (a Kinect with
face, hole and motion detectors, a thermal camera, a CO2 sensor, a microphone pair), so a
test runs in a few seconds and says exactly which class it is about.
"""

from __future__ import annotations

import copy
from typing import Any

FACE_SIGMA = [0.04, 0.04, 0.04]


def face(p: float = 0.75, size_m: float = 0.2, offset=(0.0, 0.0, 0.05)) -> dict[str, Any]:
    return {"feature": "face", "probability": p, "radius": 0.07, "offset": list(offset),
            "sigma": FACE_SIGMA, "radius_sigma": 0.003, "size_m": size_m,
            "size_sigma": 0.1 * size_m}  # fmt: skip


def heat(p: float = 0.85, temperature_c: float = 33.0, offset=(0.0, 0.0, -0.15),
         radius: float = 0.15) -> dict[str, Any]:
    return {"feature": "heat", "probability": p, "radius": radius, "offset": list(offset),
            "sigma": [0.03, 0.02, 0.02], "radius_sigma": 0.02, "temperature_c": temperature_c,
            "temperature_sigma": 1.5}  # fmt: skip


def room(width: float = 6.0, depth: float = 5.0, walls: list | None = None) -> dict[str, Any]:
    return {
        "resolution": 0.05,
        "bounds": [0.0, 0.0, width, depth],
        "walls": [
            {"start": [0.0, 0.0], "end": [width, 0.0]},
            {"start": [width, 0.0], "end": [width, depth]},
            {"start": [width, depth], "end": [0.0, depth]},
            {"start": [0.0, depth], "end": [0.0, 0.0]},
            *(walls or []),
        ],
    }


KINECT = {"name": "kinect", "rate_hz": 3.0, "view_distance": 4.0, "view_angle_deg": 57.0,
          "v_fov_deg": 43.0, "min_range": 0.5, "height": 0.5,
          "detectors": ["face", "hole", "motion"]}  # fmt: skip
THERMAL = {"name": "thermal", "rate_hz": 10.0, "view_distance": 4.0, "view_angle_deg": 57.0,
           "v_fov_deg": 43.0, "height": 0.5, "detectors": ["heat"]}  # fmt: skip
CO2 = {"name": "co2_sensor", "kind": "co2", "rate_hz": 2.0, "height": 0.4, "ambient_ppm": 450.0,
       "noise_ppm": 10.0, "detector": {"max_range_m": 2.5, "threshold_ppm": 250.0}}  # fmt: skip
MICS = {"name": "mic_pair", "kind": "microphone", "rate_hz": 4.0, "block_s": 0.25,
        "height": 0.4, "mics": [[0.0, 0.15, 0.0], [0.0, -0.15, 0.0]],
        "sample_rate_hz": 16000, "noise_dbfs": -60.0,
        "detector": {"max_range_m": 6.0, "min_radius_m": 0.4}}  # fmt: skip
FEATURE_TYPES = {"face": {"type": "face"}, "heat": {"type": "heat"}, "hole": {"type": "hole"},
                 "motion": {"type": "motion"}}  # fmt: skip


def scene(
    name: str,
    object_types: dict[str, Any],
    objects: list[dict[str, Any]],
    waypoints: list[dict[str, Any]],
    start: tuple[float, float] = (3.0, 2.8),
    yaw_deg: float = -90.0,
    map_: dict[str, Any] | None = None,
    seed: int = 5,
    false_features: dict[str, Any] | None = None,
    life_sensors: bool = True,
) -> dict[str, Any]:
    """One robot with the generated sites' sensors in ``map_`` (default: a 6 x 5 m room)."""
    out = {
        "name": name,
        "seed": seed,
        "map": map_ or room(),
        "feature_types": copy.deepcopy(FEATURE_TYPES),
        "object_types": object_types,
        "objects": objects,
        "robots": [{
            "name": "robot", "position": list(start), "yaw_deg": yaw_deg, "radius": 0.3,
            "waypoints": waypoints,
            "sensors": [copy.deepcopy(KINECT), copy.deepcopy(THERMAL)],
            "life_sensors": [copy.deepcopy(CO2), copy.deepcopy(MICS)] if life_sensors else [],
        }],
    }  # fmt: skip
    if false_features:
        out["false_features"] = false_features
    return out


def silent_victim(dwell: float = 40.0) -> dict[str, Any]:
    """Class 1: an unconscious victim (face + body heat; no motion, no voice, a faint plume
    that the CO2 sensor 2.5 m away does not smell), watched for ``dwell`` seconds."""
    types = {"unconscious": {"type": "victim", "features": [face(), heat()],
                             "life_signs": {"co2": {"excess_ppm": 300.0, "decay_length_m": 0.8,
                                                    "rise_time_s": 20.0}}}}  # fmt: skip
    objects = [{"name": "Person 1", "type": "unconscious", "position": [3.0, 0.3, 0.3]}]
    return scene("silent-victim", types, objects,
                 [{"position": [3.0, 2.8], "dwell": dwell, "yaw_deg": -90}])


def trapped_victim(seed: int = 5, calls: bool = True, co2_ppm: float = 2000.0) -> dict[str, Any]:
    """Class 4: a victim under rubble, its face hidden: seen only as body heat, smelled (CO2)
    and, when ``calls``, heard. The robot drives past with a stop and turns towards it."""
    signs: dict[str, Any] = {"co2": {"excess_ppm": co2_ppm, "decay_length_m": 1.2,
                                     "rise_time_s": 20.0}}  # fmt: skip
    if calls:
        signs["voice"] = {"level_dbfs": -20.0, "call_every_s": 6.0, "call_length_s": 1.5}
    types = {"trapped": {"type": "victim", "features": [heat(0.7, 34.0, (0.0, 0.0, 0.0), 0.2)],
                         "life_signs": signs}}  # fmt: skip
    objects = [{"name": "Person 1", "type": "trapped", "position": [3.0, 0.4, 0.15]}]
    waypoints = [
        {"position": [2.0, 1.8], "speed": 0.4},
        {"position": [2.8, 1.3], "speed": 0.4, "dwell": 10.0, "yaw_deg": -80},
        {"position": [4.5, 1.8], "speed": 0.5, "dwell": 4.0, "yaw_deg": -120},
        {"position": [5.2, 2.5], "speed": 0.5},
    ]
    return scene("trapped-victim", types, objects, waypoints, start=(0.8, 1.8), yaw_deg=-30.0,
                 seed=seed)


def open_side_caller(seed: int = 5) -> dict[str, Any]:
    """Class 4's false possible victims: a calling victim in a room whose north side is open;
    the robot, facing the opening, hears it from behind (a microphone pair cannot tell front
    from back), so the bearing points out of the site."""
    types = {"caller": {"type": "victim", "features": [face(), heat()],
                        "life_signs": {"voice": {"level_dbfs": -20.0, "call_every_s": 4.0,
                                                 "call_length_s": 2.0}}}}  # fmt: skip
    objects = [{"name": "Person 1", "type": "caller", "position": [3.0, 0.3, 0.3]}]
    map_ = room()
    map_["walls"] = [w for w in map_["walls"] if w["start"] != [6.0, 5.0]]  # no north wall
    waypoints = [
        {"position": [3.0, 2.2], "dwell": 12.0, "yaw_deg": -90},
        {"position": [3.0, 3.6], "speed": 0.4, "dwell": 15.0, "yaw_deg": 60},
        {"position": [3.0, 3.6], "dwell": 15.0, "yaw_deg": 120},
    ]
    return scene("open-side-caller", types, objects, waypoints, start=(3.0, 2.2), map_=map_,
                 seed=seed)


def hot_decoys() -> dict[str, Any]:
    """Class 5: a person in front of a wall that holds a radiator (60 C), an engine (75 C),
    a hot pipe (85 C) and sunlit rubble (30 C); a sensor-level scenario (rendered frames)."""
    return {
        "name": "hot-decoys", "seed": 3, "duration": 1.0,
        "map": {"resolution": 0.05, "bounds": [-1.0, -2.0, 3.5, 2.0], "walls": [
            {"start": [-0.9, -1.9], "end": [3.4, -1.9]}, {"start": [3.4, -1.9], "end": [3.4, 1.9]},
            {"start": [3.4, 1.9], "end": [-0.9, 1.9]}, {"start": [-0.9, 1.9], "end": [-0.9, -1.9]},
            {"start": [2.6, -1.6], "end": [2.6, 1.6]}]},
        "feature_types": {"face": {"type": "face"}, "heat": {"type": "heat"}},
        "object_types": {"person": {"type": "victim", "features": [
            {"feature": "face", "probability": 1.0, "radius": 0.1}]}},
        "robots": [{"name": "robot", "position": [0.0, 0.0], "sensors": [
            {"name": "thermal", "rate_hz": 2.0, "view_distance": 4.0, "view_angle_deg": 57.0,
             "v_fov_deg": 43.0, "height": 0.5, "detectors": ["heat"]}]}],
        "arena": {
            "walls_from_map": 1.4,
            "victims": [{"name": "Person 1", "position": [2.0, 0.15, 0.45], "yaw_deg": 180}],
            "decoys": [
                {"name": "Radiator", "kind": "radiator", "position": [2.58, -1.05, 0.3],
                 "yaw_deg": 180},
                {"name": "Engine", "kind": "engine", "position": [2.58, -0.3, 0.25],
                 "yaw_deg": 180},
                {"name": "Pipe", "kind": "pipe", "position": [2.58, 0.55, 0.95], "yaw_deg": 180},
                {"name": "Rubble", "kind": "sunlit_rubble", "position": [2.58, 0.95, 0.2],
                 "yaw_deg": 180},
            ],
        },
    }  # fmt: skip
