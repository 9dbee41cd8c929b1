"""Object classification by eq. 4.29/4.30 with the weights of Table 4.1."""

from __future__ import annotations

import pytest

from victimfusion import load_config
from victimfusion.classify import classify, object_type_scores

CONFIG = load_config()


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
