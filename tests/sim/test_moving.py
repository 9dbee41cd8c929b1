"""Moving victims in the simulator and their evaluation by trajectory (7.1)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from victimfusion.config import load_config
from victimfusion.errors import ScenarioError
from victimfusion.sim import load_scenario, simulate
from victimfusion.sim.motion import MotionSpec, ObjectPath
from victimfusion.sim.runs import run_scenario
from victimfusion.sim.scenario import builtin_path, scenario_from_mapping

SRC = Path(__file__).resolve().parents[2] / "src"
CV = {
    "feature_types": {
        name: {"position": {"method": "cv_kalman"}} for name in ("face", "heat", "motion")
    }
}


def walking_data() -> dict:
    return yaml.safe_load(builtin_path("walking-victim").read_text("utf-8"))


def test_an_object_path_walks_at_its_speed_and_stays_at_the_end():
    path = ObjectPath((0.0, 0.0, 1.0), MotionSpec(kind="walking", path=((3.0, 4.0),), speed=0.5,
                                                  start=2.0))
    assert path.position(1.0) == pytest.approx([0.0, 0.0, 1.0])
    assert path.position(4.0) == pytest.approx([0.6, 0.8, 1.0])  # 1 m along after 2 s
    assert path.position(100.0) == pytest.approx([3.0, 4.0, 1.0])
    assert path.end_time == pytest.approx(12.0)
    still = ObjectPath((1.0, 1.0, 0.2), MotionSpec(kind="waving"))
    assert not still.moves and still.position(5.0) == pytest.approx([1.0, 1.0, 0.2])


@pytest.mark.parametrize(
    ("motion", "fragment"),
    [
        ({"kind": "walking", "path": [[4.0, 7.0]], "speed": 5.0}, "walking is at most 3.0 m/s"),
        ({"kind": "crawling", "path": [[4.0, 7.0]], "speed": 1.5}, "crawling is at most 1.0 m/s"),
        ({"kind": "walking"}, "kind walking needs a path"),
        ({"kind": "waving", "path": [[1.0, 1.0]]}, "kind waving moves only a limb"),
        ({"kind": "walking", "path": [[4.0, 7.0]], "speed": True}, "objects.0.motion.speed"),
        ({"kind": "running", "path": [[4.0, 7.0]]}, "objects.0.motion.kind"),
        ({"kind": "walking", "path": [[4.0, 7.0]], "speed": -1}, "objects.0.motion.speed = -1"),
    ],
)
def test_bad_motion_is_a_named_scenario_error(motion, fragment):
    data = walking_data()
    data["objects"][0]["motion"] = motion
    with pytest.raises(ScenarioError) as exc:
        scenario_from_mapping(data, "walk.yaml")
    assert fragment in str(exc.value)
    assert "walk.yaml" in str(exc.value)


def test_waving_needs_a_motion_feature():
    data = walking_data()
    data["object_types"]["waving_person"]["features"] = data["object_types"]["waving_person"][
        "features"
    ][:2]
    with pytest.raises(ScenarioError, match="has no feature of config type motion"):
        scenario_from_mapping(data, "walk.yaml")


def test_the_ground_truth_carries_the_trajectory_and_features_follow_it():
    sim = simulate(load_scenario("walking-victim"))
    walker, waver = sim.ground_truth["objects"]
    assert walker["motion"] == "walking" and waver["motion"] == "waving"
    assert "trajectory" not in waver and waver["position"] == [5.5, 3.0, 0.3]
    traj = np.array(walker["trajectory"])
    assert traj[0].tolist() == [0.0, 4.0, 0.8, 1.5]
    assert walker["position"] == pytest.approx([4.0, 7.2, 1.5])  # at the end of the run
    speed = np.linalg.norm(np.diff(traj[:, 1:3], axis=0), axis=1) / 0.1
    assert speed.max() == pytest.approx(0.5, abs=1e-6)
    # the walker's face features are where the trajectory was at their stamp
    errors = []
    for frame, message in zip(sim.ground_truth["frames"], sim.messages, strict=True):
        for label, f in zip(frame["labels"], message["features"], strict=True):
            if label["id"] == "o0/f0":
                truth = [np.interp(frame["stamp"], traj[:, 0], traj[:, k]) for k in (1, 2, 3)]
                errors.append(np.linalg.norm(np.subtract(f["position"], truth)))
    assert len(errors) > 20 and np.mean(errors) < 0.15  # the face's noise, not the walk


def test_static_scenarios_have_no_motion_in_their_ground_truth():
    sim = simulate(load_scenario("ideal"))
    assert all("trajectory" not in o and "motion" not in o for o in sim.ground_truth["objects"])
    assert "moving" not in run_scenario(load_scenario("ideal")).evaluation


def test_the_walking_victim_keeps_one_track_with_cv_kalman_and_not_with_mean(tmp_path):
    """End to end through ``victimfusion run walking-victim``."""
    (tmp_path / "cv.yaml").write_text(yaml.safe_dump(CV))
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    rows = {}
    for name, extra in (("mean", []), ("cv", ["--config", str(tmp_path / "cv.yaml")])):
        out = tmp_path / name
        res = subprocess.run(
            [sys.executable, "-m", "victimfusion", "run", "walking-victim", "--no-mcap", "-q",
             "--out", str(out), *extra],
            capture_output=True, text=True, env=env, timeout=300,
        )
        assert res.returncode == 0, res.stderr
        evaluation = json.loads((out / "evaluation.json").read_text())
        rows[name] = {r["object"]: r for r in evaluation["moving"]}
    cv, mean = rows["cv"]["Walking Person"], rows["mean"]["Walking Person"]
    # one track per feature type (face, heat, motion); the object's id may change once
    # while its tracks are still being confirmed (fusion ids, not tracking)
    assert sorted(t.split("/")[0] for t in cv["tracks"]) == ["face", "heat", "motion"]
    assert len(cv["object_ids"]) <= 2
    assert cv["reported_rate"] >= 0.9 and cv["max_error"] < 0.3
    # the static estimator breaks it into a chain
    assert len(mean["tracks"]) > 10 and len(mean["object_ids"]) > 3
    assert mean["mean_error"] > cv["mean_error"]


def test_cv_kalman_on_the_waving_victim_finds_it_in_place():
    run = run_scenario(load_scenario("walking-victim"), load_config_cv())
    victims = run.evaluation["victims"]
    assert victims["found_victims"] == 2 and victims["false_victims"] == 0


def load_config_cv():
    from victimfusion.config import _merge, config_from_mapping, profile_mapping

    return config_from_mapping(_merge(profile_mapping("default"), CV), "<cv>")


def test_load_config_default_is_unchanged_by_motion():
    assert load_config().feature_types["face"].position.method == "mean"
