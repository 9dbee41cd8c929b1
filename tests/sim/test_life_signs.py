"""Life signs in the simulator (thesis 7.1): CO2 plumes and voices through the real detectors."""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.config import load_config
from victimfusion.detectors.sound import gcc_phat
from victimfusion.errors import ScenarioError
from victimfusion.sim import load_scenario, simulate
from victimfusion.sim.life_signs import (
    Co2SourceSpec,
    LifeSensorSpec,
    VoiceSpec,
    mic_block,
    plume_ppm,
)
from victimfusion.sim.runs import run_scenario
from victimfusion.sim.scenario import builtin_path


@pytest.fixture(scope="module")
def hidden_run():
    return run_scenario(load_scenario("hidden-victim"))


def test_the_hidden_victim_is_reported_as_a_possible_victim(hidden_run):
    run = hidden_run
    objects = {o["id"]: o for o in run.objects["objects"]}
    by_truth = {e["object"]: e for e in run.evaluation["position_errors"]}
    seen, hidden = by_truth["Person 1"], by_truth["Person 2"]
    assert objects[seen["found"]]["type"] == "victim"
    found = objects[hidden["found"]]
    assert found["type"] == "possible_victim" and hidden["distance"] < 0.5
    # heard, never seen: no camera track is part of it, and a sound track is
    assert all(t.split("/")[0] in ("sound", "co2") for t in found["tracks"])
    assert any(t.startswith("sound/") for t in found["tracks"])
    victims = run.evaluation["victims"]
    assert victims["found_victims"] == 2 and victims["false_victims"] == 0
    assert victims["duplicate_victims"] == 0
    # the CO2 tracks (spheres of the sensor's range around the robot) join the objects
    # they surround (the default profile's mahalanobis fusion cost counts their extent);
    # any left alone would be area reports, never false victims
    co2 = [t for o in objects.values() for t in o["tracks"] if t.startswith("co2/")]
    assert co2 and all(any(t in objects[e["found"]]["tracks"] for e in (seen, hidden))
                       for t in co2)
    areas = [o for o in victims["per_object"] if o["verdict"] == "area_report"]
    assert all(objects[o["id"]]["radius"] == pytest.approx(2.5) for o in areas)


def test_no_camera_feature_of_the_hidden_victim_is_ever_emitted(hidden_run):
    frames = hidden_run.sim.ground_truth["frames"]
    hidden = next(o for o in hidden_run.sim.ground_truth["objects"] if o["name"] == "Person 2")
    camera_ids = {f["id"] for f in hidden["features"] if f["feature_type"] in ("face", "heat")}
    for frame in frames:
        assert not camera_ids & set(frame["visible"])
    life = [f for f in frames if f["feature_type"] in ("co2", "sound")]
    heard = [lab for f in life for lab in f["labels"] if lab["id"] == "o1/voice"]
    assert len(heard) >= 20  # the real sound detector heard it in many blocks
    rates = {r["feature"]: r for r in hidden_run.evaluation["detection_rates"]}
    assert rates["voice"]["TP"] >= 20 and rates["co2"]["TP"] >= 20


def test_the_thesis_profile_has_no_life_sign_types():
    with pytest.raises(ScenarioError, match="feature type 'co2' is not in .*thesis"):
        simulate(load_scenario("hidden-victim"), config=load_config(profile="thesis"))


def test_the_camera_stream_is_the_same_with_and_without_life_sensors(tmp_path):
    data = yaml.safe_load(builtin_path("hidden-victim").read_text("utf-8"))
    data["duration"] = 8.0
    without = copy.deepcopy(data)
    without["robots"][0]["life_sensors"] = []
    with_life = simulate(load_scenario(write(tmp_path, data, "a.yaml")))
    plain = simulate(load_scenario(write(tmp_path, without, "b.yaml")))
    cams = [m for m in with_life.messages if m["feature_type"] in ("face", "heat")]
    assert cams == plain.messages
    stamps = [m["stamp"] for m in with_life.messages]
    assert stamps == sorted(stamps)
    assert len(with_life.messages) == len(with_life.ground_truth["frames"])


def write(tmp_path, data, name):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"rate_hz": 500}, "life_sensors.1.rate_hz"),
        ({"kind": "geiger"}, "life_sensors.1.kind"),
        ({"mics": [[0, 0, 0]] * 9}, "1 to 8 microphones"),
        ({"block_s": 0.5}, "blocks would overlap"),
        ({"detector": {"type": "co2"}}, "detector.type: set by the sensor"),
        ({"sample_rate_hz": 1_000_000}, "life_sensors.1.sample_rate_hz"),
        ({"noise_dbfs": float("nan")}, "life_sensors.1.noise_dbfs"),
    ],
)
def test_life_sensor_fields_are_validated_and_bounded(tmp_path, change, message):
    data = yaml.safe_load(builtin_path("hidden-victim").read_text("utf-8"))
    data["robots"][0]["life_sensors"][1].update(change)
    with pytest.raises(ScenarioError, match="hidden-victim.yaml") as err:
        load_scenario(write(tmp_path, data, "hidden-victim.yaml"))
    assert message in str(err.value)


def test_bad_detector_settings_name_the_sensor(tmp_path):
    data = yaml.safe_load(builtin_path("hidden-victim").read_text("utf-8"))
    data["robots"][0]["life_sensors"][0]["detector"] = {"threshold_ppm": -3}
    with pytest.raises(ScenarioError, match=r"life_sensors.0.detector: .*threshold_ppm"):
        simulate(load_scenario(write(tmp_path, data, "x.yaml")))


def test_life_sign_fields_are_validated(tmp_path):
    data = yaml.safe_load(builtin_path("hidden-victim").read_text("utf-8"))
    data["object_types"]["hidden_victim"]["life_signs"]["voice"]["call_length_s"] = 9.0
    with pytest.raises(ScenarioError, match="call_length_s must not exceed call_every_s"):
        load_scenario(write(tmp_path, data, "x.yaml"))


@settings(max_examples=30, deadline=None)
@given(r1=st.floats(0.0, 10.0), dr=st.floats(0.01, 10.0), t=st.floats(0.0, 1000.0))
def test_the_plume_falls_with_distance_and_builds_up_in_time(r1, dr, t):
    src = Co2SourceSpec(excess_ppm=2000.0, decay_length_m=1.5, rise_time_s=30.0)
    assert plume_ppm(r1 + dr, src, t) <= plume_ppm(r1, src, t)
    assert plume_ppm(r1, src, t) <= plume_ppm(r1, src, t + 10.0) <= 2000.0
    assert plume_ppm(0.5, src, 1e6) == pytest.approx(2000.0)


def test_each_microphone_hears_the_voice_with_its_geometric_delay():
    sensor = LifeSensorSpec(name="m", kind="microphone", block_s=0.25, noise_dbfs=-80.0)
    voice = VoiceSpec(call_every_s=1.0, call_length_s=1.0, first_call_s=0.0)
    mics = np.array([[0.0, 0.15, 0.4], [0.0, -0.15, 0.4]])
    source = np.array([2.0, 1.5, 0.4])
    x = mic_block(sensor, mics, [(source, voice, 1)], 0.3, np.random.default_rng(0))
    expected = (np.linalg.norm(mics[1] - source) - np.linalg.norm(mics[0] - source)) / 343.0
    got = gcc_phat(x[:, 0], x[:, 1], 16000, 0.3 / 343.0, (300.0, 3400.0))
    assert got == pytest.approx(expected, abs=1.0 / 16000)
    quiet = mic_block(sensor, mics, [], 0.3, np.random.default_rng(0))
    assert float(np.std(quiet)) < 1e-3 < float(np.std(x))


def test_the_sensor_level_run_reads_the_life_sensors_too(tmp_path):
    from victimfusion.sim.sensor_run import run_sensor_scenario

    data = yaml.safe_load(builtin_path("hidden-victim").read_text("utf-8"))
    data["duration"] = 12.0
    out = run_sensor_scenario(load_scenario(write(tmp_path, data, "short.yaml")))
    messages = out.sim.messages
    truth = out.sim.ground_truth
    lines = [f["line"] for f in truth["frames"]]  # one frame per feature type and tick
    assert lines == sorted(lines) and len(set(lines)) == len(lines)
    for f in truth["frames"]:
        assert messages[f["line"]]["feature_type"] == f["feature_type"]
    heard = [m for m in messages if m["feature_type"] == "sound" and m["features"]]
    assert len(heard) >= 5 and all(m["sensor"]["fov"]["kind"] == "sphere" for m in heard)
    # the voice is Person 2's (the arena's object of the same name), never a camera's
    person2 = next(o for o in truth["objects"] if o["name"] == "Person 2")
    assert "o1/voice" in {f["id"] for f in person2["features"]}
    labels = [lab for f in truth["frames"] if f["feature_type"] == "sound" for lab in f["labels"]]
    assert labels and all(lab["id"] == "o1/voice" for lab in labels)
    rates = {r["feature"]: r for r in out.evaluation["detection_rates"]}
    assert rates["voice"]["TP"] == len(labels)
