"""Class 5 of unseen sites: hot decoys are found at their true temperature on rendered frames,
so the classifier's person band (not the detector's range) tells them from a person."""

from __future__ import annotations

import pytest

from victimfusion.classify import classify_evidence
from victimfusion.config import load_config
from victimfusion.detectors.run import run_detections
from victimfusion.sim.scenario import scenario_from_mapping
from victimfusion.sim.sensor_level import SensorLevelSim

from .scenes import hot_decoys

TRUE_C = {"Radiator": 60.0, "Engine": 75.0, "Pipe": 85.0, "Rubble": 30.0, "Person 1": 34.0}


def _blobs(profile: str) -> dict[str, list]:
    sim = SensorLevelSim(scenario_from_mapping(hot_decoys(), source="<hot decoys>"),
                         config=load_config(profile=profile), backend="numpy")
    rendered = sim.render_frame(0.0, 0, 0)
    (heat,) = run_detections(sim.detectors["thermal"], rendered.frame)
    out: dict[str, list] = {}
    for blob, feature in zip(heat.blobs, heat.batch.features, strict=True):
        label = sim._label(rendered, "heat", blob, None)["id"].split("/")[0]
        out.setdefault(label, []).append(feature)
    return out


@pytest.fixture(scope="module")
def default_blobs():
    return _blobs("default")


def test_every_hot_decoy_is_one_blob_at_its_true_temperature(default_blobs):
    for name in ("Radiator", "Engine", "Pipe"):
        (f,) = default_blobs[name]  # the hot core and its rim: one blob
        assert f.temperature_max_c == pytest.approx(TRUE_C[name], abs=1.5), name
        assert f.temperature_c > 50.0, name  # its mean says "no person"


def test_the_person_and_the_sunlit_rubble_keep_their_own_temperatures(default_blobs):
    (person,) = default_blobs["Person 1"]
    assert 28.0 <= person.temperature_c <= 38.0 and person.temperature_max_c < 38.0
    (rubble,) = default_blobs["Rubble"]
    assert rubble.temperature_c == pytest.approx(30.0, abs=1.0)


def test_the_person_band_decides_what_a_hot_decoy_is(default_blobs):
    config = load_config()
    evidence = {"face": (60, 45), "heat": (180, 150)}  # a face-like pattern on the decoy
    for name in ("Radiator", "Engine", "Pipe"):
        (f,) = default_blobs[name]
        best, _ = classify_evidence(config, evidence, {"temperature_c": f.temperature_c})
        assert best not in ("victim", "possible_victim"), name
    (person,) = default_blobs["Person 1"]
    best, _ = classify_evidence(config, evidence, {"temperature_c": person.temperature_c})
    assert best == "victim"


def test_the_thesis_profile_keeps_the_thesis_range():
    blobs = _blobs("thesis")  # 25-50 C (4.2.6): the engine and the pipe are not heat at all
    assert "Engine" not in blobs and "Pipe" not in blobs and "Person 1" in blobs
