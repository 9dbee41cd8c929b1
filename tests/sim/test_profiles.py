"""Profiles on the built-in tests of chapter 6: `thesis` gives today's tables exactly, the
default profile makes no false victim and misses no detectable victim on them."""

from __future__ import annotations

import pytest

from victimfusion.config import load_config
from victimfusion.sim import load_scenario
from victimfusion.sim.runs import run_scenario

# (correct, false, missing, wrong type) per object type and (correct, false, missing) per
# simulated feature type, with the thesis profile and each scenario's own seed: the
# tables of this reproduction of 6.1 (Tables 6.3/6.4), 6.2 (6.8/6.9) and 6.3 (6.13/6.14).
THESIS_TABLES = {
    "ideal": (
        {"victim": (1, 0, 0, 0), "qr_code": (1, 0, 0, 0)},
        {
            "face": (1, 0, 0),
            "heat": (1, 0, 0),
            "hole": (1, 0, 0),
            "qr_big": (1, 0, 0),
            "qr_small": (1, 0, 0),
        },
    ),
    "long-distance": (
        {
            "heated_hole": (1, 0, 0, 0),
            "hole": (1, 0, 0, 0),
            "victim": (1, 0, 0, 0),
            "qr_code": (1, 0, 1, 0),
        },
        {
            "face": (1, 0, 0),
            "heat": (2, 0, 0),
            "hole": (2, 0, 0),
            "qr_big": (1, 0, 0),
            "qr_side": (0, 0, 1),
            "qr_small": (0, 0, 2),
        },
    ),
    "moving-robot": (
        {
            "face": (1, 4, 0, 0),
            "heat_source": (0, 1, 0, 0),
            "heated_hole": (1, 0, 0, 0),
            "hole": (1, 3, 2, 1),
            "victim": (2, 0, 1, 0),
            "qr_code": (5, 0, 0, 0),
        },
        {
            "face": (3, 5, 1),
            "heat": (3, 1, 1),
            "hole": (4, 3, 3),
            "qr_big": (5, 0, 0),
            "qr_small": (0, 0, 5),
        },
    ),
}


@pytest.fixture(scope="module")
def runs():
    out = {}
    for name in THESIS_TABLES:
        scenario = load_scenario(name)
        for profile in ("thesis", "default"):
            out[name, profile] = run_scenario(scenario, load_config(profile=profile))
    return out


@pytest.mark.parametrize("name", list(THESIS_TABLES))
def test_the_thesis_profile_reproduces_the_tables(runs, name):
    ev = runs[name, "thesis"].evaluation
    objects, tracks = THESIS_TABLES[name]
    got = {
        r["type"]: (r["correct"], r["false"], r["missing"], r["wrong_type"])
        for r in ev["objects"]
        if any((r["correct"], r["false"], r["missing"], r["wrong_type"]))
    }
    assert got == objects
    assert {r["feature"]: (r["correct"], r["false"], r["missing"]) for r in ev["tracks"]} == tracks


def test_the_thesis_profile_books_the_false_face_at_hole_1_as_a_false_victim(runs):
    v = runs["moving-robot", "thesis"].evaluation["victims"]
    assert v["false_victims"] == 1  # the wood-grain face fused with Hole 1 (Table 4.1)
    assert [m["name"] for m in v["missed"]] == ["Person 3"]
    assert not v["missed"][0]["detectable"]  # heating pad off, face in shadow (6.3)


@pytest.mark.parametrize("name", list(THESIS_TABLES))
def test_the_default_profile_has_no_false_and_no_missed_detectable_victim(runs, name):
    run = runs[name, "default"]
    v = run.evaluation["victims"]
    assert (v["false_victims"], v["missed_detectable_victims"], v["duplicate_victims"]) == (0, 0, 0)
    assert v["found_victims"] == v["detectable_victims"] >= 1
    # Same features, same tracks of the thesis' types: only the classification differs.
    assert run.evaluation["profile"] == "default"
