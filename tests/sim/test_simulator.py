"""The victim simulator (thesis 5.6) and the built-in tests of chapter 6."""

from __future__ import annotations

import copy
import json
import math
from collections import Counter

import numpy as np
import pytest

from victimfusion.config import load_config
from victimfusion.geometry.fov import points_in_view
from victimfusion.messages import FeatureBatch, SensorView, parse_message
from victimfusion.sim import (
    RobotPath,
    load_scenario,
    rasterise_walls,
    scenario_from_mapping,
    simulate,
)
from victimfusion.sim.scenario import WallSpec

from .test_scenario import MINIMAL


def test_ideal_finds_every_object_with_the_right_type(ideal_run):
    truth = ideal_run.sim.ground_truth["objects"]
    objects = ideal_run.objects["objects"]
    assert len(objects) == len(truth) == 2
    for t in truth:
        near = [o for o in objects if math.dist(o["position"], t["position"]) < 0.1]
        assert [o["type"] for o in near] == [t["type"]], t["name"]
    # Table 6.3: one correct track per feature, nothing false or missing.
    for row in ideal_run.evaluation["tracks"]:
        assert (row["correct"], row["false"], row["missing"]) == (1, 0, 0), row


def test_moving_robot_evaluation_adds_up_to_the_ground_truth(moving_run):
    ev = moving_run.evaluation
    gt = moving_run.sim.ground_truth
    objects = moving_run.objects["objects"]
    tracks = moving_run.tracks["tracks"]
    true_types = Counter(o["type"] for o in gt["objects"])
    rows = {r["type"]: r for r in ev["objects"]}
    for name, n in true_types.items():
        r = rows[name]
        assert r["correct"] + r["missing"] + r["wrong_type"] == n, name
    assert sum(r["correct"] + r["wrong_type"] + r["false"] for r in rows.values()) == len(objects)
    assert sum(r["correct"] for r in rows.values()) >= 8  # most objects are found (6.3)
    # Tracks: per config type, correct + missing = true features, correct + false = tracks.
    per_type = Counter(f["feature_type"] for o in gt["objects"] for f in o["features"])
    track_types = Counter(t["feature_type"] for t in tracks)
    by_type: dict[str, list[dict]] = {}
    for r in ev["tracks"]:
        by_type.setdefault(r["feature_type"], []).append(r)
    for ftype, rs in by_type.items():
        assert sum(r["correct"] + r["missing"] for r in rs) == per_type[ftype], ftype
        assert sum(r["correct"] + r["false"] for r in rs) == track_types[ftype], ftype
    # Detection rates: P = TP + FN, N = TN + FP, TP + FP = the features emitted of that type.
    emitted = Counter()
    for frame, msg in zip(gt["frames"], moving_run.sim.messages, strict=True):
        assert len(frame["labels"]) == len(msg["features"])
        emitted.update(label["feature"] for label in frame["labels"])
    for r in ev["detection_rates"]:
        assert r["P"] == r["TP"] + r["FN"] and r["N"] == r["TN"] + r["FP"]
        assert r["TP"] + r["FP"] == emitted[r["feature"]], r["label"]
    assert ev["totals"]["true_objects"] == len(gt["objects"]) == 14


def test_every_tick_emits_one_valid_batch_per_detector_empty_ones_included(moving_run):
    scenario = moving_run.sim.scenario
    duration = moving_run.sim.ground_truth["duration"]
    expected = sum(
        math.ceil(duration * s.rate_hz - 1e-9) * len(s.detectors)
        for r in scenario.robots
        for s in r.sensors
    )
    messages = moving_run.sim.messages
    assert len(messages) == expected
    stamps = [m["stamp"] for m in messages]
    assert stamps == sorted(stamps)
    batches = [parse_message(json.loads(json.dumps(m))) for m in messages]
    assert all(isinstance(b, FeatureBatch) for b in batches)
    assert any(not b.features for b in batches)
    b = batches[0]
    assert b.sensor.fov.h_fov_deg == 57.0 and b.sensor.fov.max_range == 4.0
    assert b.sensor.position[2] == 0.5
    assert all(f.text for b in batches if b.feature_type == "qr" for f in b.features)


def test_same_seed_same_stream_other_seed_other_stream():
    scenario = load_scenario("long-distance")
    a = simulate(scenario, seed=3).messages
    b = simulate(scenario, seed=3).messages
    c = simulate(scenario, seed=4).messages
    assert json.dumps(a) == json.dumps(b)
    assert json.dumps(a) != json.dumps(c)


def _behind_the_wall_scenario():
    data = copy.deepcopy(MINIMAL)
    data["duration"] = 10.0
    data["robots"][0]["waypoints"] = []
    data["map"] = {
        "bounds": [0, 0, 5, 4],
        "walls": [{"start": [2.0, 2.3], "end": [2.0, 3.7], "thickness": 0.1}],
    }
    # Both dolls are inside the view (robot at (0.5, 2), facing +x); a wall hides one.
    data["objects"] = [
        {"name": "hidden", "type": "doll", "position": [3.0, 2.6, 0.5]},
        {"name": "seen", "type": "doll", "position": [3.0, 1.5, 0.5]},
    ]
    return scenario_from_mapping(data, "wall.yaml")


def test_an_object_behind_a_wall_is_never_detected():
    scenario = _behind_the_wall_scenario()
    result = simulate(scenario, seed=2)
    gt = result.ground_truth
    hidden = [f["id"] for f in gt["objects"][0]["features"]]
    seen = [f["id"] for f in gt["objects"][1]["features"]]
    labels = [lab["id"] for fr in gt["frames"] for lab in fr["labels"]]
    assert not set(hidden) & set(labels)
    assert not any(set(hidden) & set(fr["visible"]) for fr in gt["frames"])
    assert labels.count(seen[0]) == len(gt["frames"])  # probability 1, always in view
    view = SensorView.model_validate(result.messages[0]["sensor"])
    assert points_in_view(view, np.array([[3.0, 2.6, 0.5]]))[0]  # in view, only the wall hides it
    near_hidden = [
        f
        for m in result.messages
        for f in m["features"]
        if math.dist(f["position"], (3.0, 2.6, 0.5)) < 0.5
    ]
    assert near_hidden == []


def test_false_features_clutter_in_view_and_persistent_ones_at_their_place():
    data = copy.deepcopy(MINIMAL)
    data["objects"] = []
    data["duration"] = 40.0
    data["robots"][0]["waypoints"] = []
    data["false_features"] = {
        "clutter": [{"feature": "face", "rate": 2.0, "radius": 0.05, "z_range": [0.3, 0.7]}],
        "persistent": [
            {
                "name": "wood grain",
                "feature": "face",
                "position": [2.5, 2.2, 0.5],
                "probability": 0.5,
                "radius": 0.07,
                "sigma": [0.01, 0.01, 0.01],
            }
        ],
    }
    result = simulate(scenario_from_mapping(data, "false.yaml"), seed=5)
    clutter, persistent = [], []
    for frame, msg in zip(result.ground_truth["frames"], result.messages, strict=True):
        view = SensorView.model_validate(msg["sensor"])
        for label, f in zip(frame["labels"], msg["features"], strict=True):
            (clutter if label["source"] == "clutter" else persistent).append(f["position"])
            if label["source"] == "clutter":
                assert points_in_view(view, np.array([f["position"]]))[0]
                assert 0.3 <= f["position"][2] <= 0.7
    n = len(result.messages)
    assert 1.5 * n < len(clutter) < 2.5 * n  # Poisson, rate 2 per frame
    assert 0.3 * n < len(persistent) < 0.7 * n
    assert max(math.dist(p, (2.5, 2.2, 0.5)) for p in persistent) < 0.1


def test_noise_and_detection_probability_follow_the_object_type():
    data = copy.deepcopy(MINIMAL)
    data["duration"] = 80.0
    data["robots"][0]["waypoints"] = []
    data["object_types"]["doll"]["features"][0].update(
        probability=0.3, sigma=[0.02, 0.01, 0.005], radius_sigma=0.004
    )
    result = simulate(scenario_from_mapping(data, "noise.yaml"), seed=1)
    feats = np.array(
        [f["position"] + [f["radius"]] for m in result.messages for f in m["features"]]
    )
    assert abs(len(feats) / len(result.messages) - 0.3) < 0.05
    np.testing.assert_allclose(feats[:, :3].mean(axis=0), [2.5, 2.0, 0.5], atol=0.005)
    np.testing.assert_allclose(feats.std(axis=0), [0.02, 0.01, 0.005, 0.004], rtol=0.2)


def test_robot_path_speeds_dwell_and_heading():
    scenario = load_scenario("moving-robot")
    path = RobotPath(scenario.robots[0])
    assert path.pose(0.0) == pytest.approx((1.0, 1.5, 0.0))
    assert path.pose(14.9) == pytest.approx((1.0, 1.5, 0.0))  # dwell 15 s facing 0 deg
    # Then 0.3 m/s towards (2.0, 2.5), facing the direction of travel.
    leg = math.hypot(1.0, 1.0) / 0.3
    x, y, yaw = path.pose(15.0 + leg / 2)
    assert (x, y) == pytest.approx((1.5, 2.0)) and yaw == pytest.approx(math.pi / 4)
    assert path.pose(15.0 + leg + 1.0)[2] == pytest.approx(math.pi / 2)  # dwell facing 90 deg
    end = path.pose(path.duration + 100.0)
    assert end[:2] == pytest.approx((1.5, 2.5)) and end[2] == pytest.approx(math.pi)


def test_walls_are_rasterised_with_their_thickness():
    grid = rasterise_walls(
        [WallSpec(start=(1.0, 0.0), end=(1.0, 2.0), thickness=0.2)], (0.0, 0.0, 2.0, 2.0), 0.05
    )
    assert grid.width == 40 and grid.height == 40
    assert grid.value_at([[1.0, 1.0], [0.92, 1.0], [1.08, 1.0]]).tolist() == [100, 100, 100]
    assert grid.value_at([[0.85, 1.0], [1.15, 1.0], [0.5, 0.5]]).tolist() == [0, 0, 0]


def test_the_stream_replays_through_the_world_model_to_the_same_result(ideal_run):
    from victimfusion.geometry.visibility import OcclusionTest
    from victimfusion.sim import make_caster
    from victimfusion.world import WorldModel

    sim = ideal_run.sim
    wm = WorldModel(load_config(), occlusion=OcclusionTest(make_caster(sim.scenario, sim.grid)))
    for line in (json.dumps(m) for m in sim.messages):
        wm.handle(json.loads(line))
    wm.flush()
    assert wm.tracks_document() == ideal_run.tracks
    assert wm.objects_document() == ideal_run.objects
