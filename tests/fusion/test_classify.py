"""Object classification: eq. 4.29/4.30 with the weights of Table 4.1 (profile thesis), and
contrary evidence (the default profile's ``evidence`` method)."""

from __future__ import annotations

import math

import pytest

from victimfusion import load_config
from victimfusion.classify import (
    classify,
    classify_evidence,
    feature_log_likelihood,
    object_type_scores,
)

CONFIG = load_config(profile="thesis")
DEFAULT = load_config()


@pytest.mark.parametrize(
    ("feature_types", "expected"),
    [
        (["face"], "face"),
        (["heat"], "heat_source"),
        (["hole"], "hole"),
        (["heat", "hole"], "heated_hole"),
        (["face", "heat"], "victim"),
        (["face", "heat", "motion"], "victim"),
        (["face", "heat", "hole"], "victim"),  # test 6.1: a doll and a heating pad in a hole
        (["heat", "motion"], "heat_source"),  # 0.9 beats (0.9 + 0.9) / 3: a face is needed
        (["qr"], "qr_code"),
        (["face", "heat", "verified_victim"], "verified_victim"),
        (["face", "heat", "false_victim"], "false_victim"),
        (["hole", "false_victim"], "false_victim"),
    ],
)
def test_table_4_1_classification(feature_types, expected):
    object_type, scores = classify(CONFIG, [(ft, 0.9) for ft in feature_types])
    assert object_type == expected
    assert set(scores) == set(CONFIG.object_types)  # every type's score is kept


def test_eq_4_29_numbers():
    scores = object_type_scores(CONFIG, {"face": 0.9, "heat": 0.8})
    assert scores["victim"] == pytest.approx((0.9 + 0.8) / 3)  # face, heat, motion weigh 1
    assert scores["face"] == pytest.approx(0.9 - 2 * 0.8)
    assert scores["heat_source"] == pytest.approx(0.8 - 2 * 0.9)
    assert scores["heated_hole"] == pytest.approx((-2 * 0.9 + 0.8) / 2)
    assert scores["qr_code"] == 0.0


def test_only_the_most_probable_track_of_a_type_counts():
    _, scores = classify(CONFIG, [("qr", 0.3), ("qr", 0.8), ("qr", 0.5)])
    assert scores["qr_code"] == pytest.approx(0.8)


def test_verification_dominates():
    # A very probable victim still becomes false_victim when the operator says so (4.6).
    object_type, scores = classify(
        CONFIG, [("face", 0.999), ("heat", 0.999), ("motion", 0.999), ("false_victim", 1.0)]
    )
    assert object_type == "false_victim" and scores["false_victim"] == pytest.approx(1.0)


def test_lone_motion_is_a_motion_object_in_the_default_profile():
    assert classify(CONFIG, [("motion", 0.9)])[0] == "victim"  # Table 4.1: motion -> victim
    assert classify(DEFAULT, [("motion", 0.9)])[0] == "motion"
    assert classify(DEFAULT, [("motion", 0.9), ("heat", 0.9), ("face", 0.9)])[0] == "victim"
    # Contrary evidence: motion seen often, a face and heat looked for and never seen.
    best, _ = classify_evidence(DEFAULT, {"motion": (50, 40), "face": (50, 0), "heat": (150, 0)})
    assert best == "motion"


def test_feature_likelihood_is_the_presence_mixture_of_two_binomials():
    # pi d^k (1-d)^(n-k) + (1-pi) f^k (1-f)^(n-k), without the binomial coefficient
    got = feature_log_likelihood(10, 7, 0.9, 0.6, 0.05)
    want = 0.9 * 0.6**7 * 0.4**3 + 0.1 * 0.05**7 * 0.95**3
    assert got == pytest.approx(math.log(want))
    assert feature_log_likelihood(0, 0, 0.9, 0.6, 0.05) == 0.0  # never looked: no evidence
    # Many looks decide presence; the term then saturates at log pi or log(1 - pi).
    assert feature_log_likelihood(400, 0, 0.9, 0.6, 0.05) == pytest.approx(
        math.log(0.1) + 400 * math.log(0.95), rel=1e-9
    )


def test_looked_for_heat_200_times_never_warm_counts_against_victim():
    face = (60, 45)
    warm = classify_evidence(DEFAULT, {"face": face, "heat": (200, 150)})
    cold = classify_evidence(DEFAULT, {"face": face, "heat": (200, 0)})
    unseen = classify_evidence(DEFAULT, {"face": face})  # the thermal camera never looked
    assert warm[0] == "victim" and cold[0] == "face"
    assert warm[1]["victim"] > unseen[1]["victim"] > cold[1]["victim"]
    # Table 4.1 cannot tell the cold face from the warm one without a heat track.
    assert classify(CONFIG, [("face", 0.99)])[0] == "face"
    # A false face fused with a hole that was never warm is not a victim.
    best, scores = classify_evidence(
        DEFAULT, {"face": (80, 28), "hole": (80, 56), "heat": (300, 0)}
    )
    assert best != "victim" and scores["victim"] < 0.5
    # The operator's types are reached only by verification.
    assert scores["verified_victim"] == scores["false_victim"] == 0.0
    assert sum(scores.values()) == pytest.approx(1.0)


def test_evidence_classification_of_the_thesis_objects():
    cases = {
        "victim": {"face": (50, 40), "heat": (150, 120)},
        "heated_hole": {"hole": (50, 35), "heat": (150, 120), "face": (50, 0)},
        "victim_in_hole": {"hole": (50, 35), "heat": (150, 120), "face": (50, 40)},
        "hole": {"hole": (50, 35), "heat": (150, 0), "face": (50, 0)},
        "heat_source": {"heat": (150, 120), "face": (50, 0)},
        "qr_code": {"qr": (50, 35), "face": (50, 0), "heat": (150, 0)},
    }
    for name, evidence in cases.items():
        want = "victim" if name == "victim_in_hole" else name
        assert classify_evidence(DEFAULT, evidence)[0] == want, name
