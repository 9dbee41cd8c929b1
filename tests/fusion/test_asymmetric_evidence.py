"""Asymmetric evidence (E4, DESIGN "Decisions where the thesis is open"): a sign a victim need
not show never demotes a face + body-heat object out of the victim types."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from victimfusion.classify import classify_evidence
from victimfusion.config import load_config

CONFIG = load_config()
VICTIM_CLASS = ("victim", "possible_victim")
OPTIONAL = ("motion", "co2", "sound")


@st.composite
def counts(draw, max_looks=400):
    looks = draw(st.integers(0, max_looks))
    return looks, draw(st.integers(0, looks))


@settings(max_examples=150, deadline=None)
@given(
    face=counts(),
    heat=counts(),
    optional=st.dictionaries(st.sampled_from(OPTIONAL), counts(), max_size=3),
    misses=st.dictionaries(st.sampled_from(OPTIONAL), st.integers(1, 100_000), min_size=1),
)
def test_empty_looks_of_an_optional_sign_never_demote_a_victim(face, heat, optional, misses):
    base = {"face": face, "heat": heat}
    best, _ = classify_evidence(CONFIG, base)
    if best not in VICTIM_CLASS:
        return
    evidence = dict(base)
    evidence.update(optional)
    for ftype, m in misses.items():
        looks, seen = evidence.get(ftype, (0, 0))
        evidence[ftype] = (looks + m, seen)
    best_after, scores = classify_evidence(CONFIG, evidence)
    assert best_after in VICTIM_CLASS, (evidence, scores)


@settings(max_examples=100, deadline=None)
@given(
    face=counts(), heat=counts(), misses=st.integers(1, 100_000),
    ftype=st.sampled_from(OPTIONAL),
)
def test_looks_that_saw_nothing_leave_the_victim_where_it_was(face, heat, misses, ftype):
    base = {"face": face, "heat": heat}
    before, s0 = classify_evidence(CONFIG, base)
    after, s1 = classify_evidence(CONFIG, {**base, ftype: (misses, 0)})
    if before == "victim":
        assert after == "victim" and s1["victim"] >= s0["victim"] - 1e-9


def test_a_watched_silent_victim_stays_a_victim():
    # the numbers: 2 minutes in view, no motion, voice, CO2 or hole ever seen
    evidence = {"face": (422, 324), "heat": (1410, 1196), "hole": (422, 0),
                "motion": (422, 0), "sound": (560, 0), "co2": (75, 0)}  # fmt: skip
    best, scores = classify_evidence(CONFIG, evidence)
    assert best == "victim" and scores["victim"] > 0.5


def test_contrary_evidence_still_counts_where_the_place_must_show_it():
    # a face the thermal camera looked at 400 times without seeing heat is a face
    best, _ = classify_evidence(CONFIG, {"face": (300, 250), "heat": (400, 0), "sound": (300, 0)})
    assert best == "face"


def test_sightings_of_an_optional_sign_still_count_for_the_victim():
    without, s0 = classify_evidence(CONFIG, {"face": (100, 80), "heat": (300, 250)})
    _, s1 = classify_evidence(CONFIG, {"face": (100, 80), "heat": (300, 250), "sound": (200, 60)})
    assert without == "victim" and s1["victim"] + s1["possible_victim"] > s0["victim"]


def test_optional_names_known_feature_types():
    import pytest

    from victimfusion.config import Config

    data = CONFIG.model_dump()
    data["object_types"]["victim"]["optional"] = ["smell"]
    with pytest.raises(ValueError, match="object_types.victim.optional: unknown feature type"):
        Config.model_validate(data)
