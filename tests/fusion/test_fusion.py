"""Object fusion (thesis 4.4, Algorithm 2, Figures 4.18 and 4.19) and its rules."""

from __future__ import annotations

import pytest

from victimfusion import load_config
from victimfusion.fusion.hypothesis import FusionRules, FusionTrack
from victimfusion.fusion.literal import enumerate_hypotheses, fuse_literal
from victimfusion.fusion.objects import (
    circumscribed_sphere,
    probability_combination,
    probability_max,
    probability_mean,
    weighted_mean,
)
from victimfusion.fusion.search import clusters, fuse

CONFIG = load_config(profile="thesis")
RULES = FusionRules.from_config(CONFIG)
TYPES = {name: k for k, name in enumerate(RULES.type_names)}


def tracks(*specs):
    """FusionTracks from (type, position, radius[, probability]) in key order."""
    out = []
    for i, spec in enumerate(sorted(specs, key=lambda s: TYPES[s[0]])):
        ftype, pos, radius = spec[:3]
        prob = spec[3] if len(spec) > 3 else 0.9
        out.append(
            FusionTrack(
                key=i,
                id=f"{ftype}/{i}",
                type_index=TYPES[ftype],
                position=pos,
                radius=radius,
                probability=prob,
                weight=1.0,
            )
        )
    return out


def chosen_ids(hypotheses):
    return [tuple(t.id for t in h.tracks) for h in hypotheses]


def both(ts, rules=RULES):
    literal = fuse_literal(rules, ts)
    production = fuse(rules, ts)
    assert chosen_ids(production) == chosen_ids(literal)
    assert [h.score for h in production] == [h.score for h in literal]
    return chosen_ids(literal)


def test_scores_eq_4_21_to_4_23():
    p, new = RULES.penalty_no_feature, RULES.penalty_new_object
    face, heat = tracks(("face", (0.0, 0.0, 0.0), 0.1), ("heat", (0.3, 0.4, 0.0), 0.2))
    hyps = {
        tuple(t.id for t in h.tracks): h.score for h in enumerate_hypotheses(RULES, [face, heat])
    }
    slots = RULES.total_slots  # 1 + 1 + 1 + 1 + 3 + 1 + 1 = 9
    assert slots == 9
    # face starts an object (eq. 4.23, N_t = 0), heat joins at distance 0.5 (eq. 4.21),
    # the other 7 slots stay empty (eq. 4.22)
    assert hyps[(face.id, heat.id)] == pytest.approx(new + 0.5 + 7 * p)
    # heat alone: eq. 4.23 with N_t = 1 (the face slot), then 7 empty slots
    assert hyps[(heat.id,)] == pytest.approx(new + p * 1 + 7 * p)
    assert hyps[(face.id,)] == pytest.approx(new + 8 * p) == RULES.singleton_score()


def test_figure_4_18_victim_and_heated_hole_share_one_heat_track():
    # A victim (face + heat) and a heated hole (heat + hole) around one heat blob.
    ts = tracks(
        ("face", (0.0, 0.0, 0.4), 0.1),
        ("heat", (0.4, 0.0, 0.4), 0.3),
        ("hole", (0.81, 0.0, 0.4), 0.15),
    )
    chosen = both(ts)
    assert chosen == [("face/0", "heat/1"), ("heat/1", "hole/2")]
    # All three in one object scores more: 0.4 + 0.61 = 1.01 > 0.4 + p(0.5) for the empty hole slot.


def test_shared_track_cannot_make_a_second_object_alone_but_a_lone_heat_track_can():
    victim = tracks(("face", (0.0, 0.0, 0.4), 0.1), ("heat", (0.2, 0.0, 0.4), 0.3))
    assert both(victim) == [("face/0", "heat/1")]  # no extra {heat} object
    lone = tracks(("heat", (0.0, 0.0, 0.4), 0.3))
    assert both(lone) == [("heat/0",)]


def test_non_shared_tracks_are_not_shared():
    # A face between two holes: it goes to one object only.
    ts = tracks(
        ("face", (0.0, 0.0, 0.0), 0.1),
        ("hole", (-0.2, 0.0, 0.0), 0.1),
        ("hole", (0.25, 0.0, 0.0), 0.1),
    )
    chosen = both(ts)
    assert chosen == [("face/0", "hole/1"), ("hole/2",)]


def test_figure_4_19_hypotheses_of_qr_codes_are_combinations():
    codes = tracks(*[("qr", (0.1 * i, 0.0, 0.8), 0.05) for i in range(3)])
    hyps = [tuple(t.id for t in h.tracks) for h in enumerate_hypotheses(RULES, codes)]
    # 3 + 3 + 1 = 7 combinations of up to 3 of 3 codes, no permutation twice
    assert sorted(hyps) == sorted(
        [
            ("qr/0",),
            ("qr/1",),
            ("qr/2",),
            ("qr/0", "qr/1"),
            ("qr/0", "qr/2"),
            ("qr/1", "qr/2"),
            ("qr/0", "qr/1", "qr/2"),
        ]
    )
    # ... and the whole sheet is one object (each filled slot saves a penalty)
    assert both(codes) == [("qr/0", "qr/1", "qr/2")]


def test_four_codes_with_three_slots_make_two_objects():
    codes = tracks(*[("qr", (0.1 * i, 0.0, 0.8), 0.05) for i in range(4)])
    chosen = both(codes)
    assert len(chosen) == 2 and sorted(len(c) for c in chosen) == [1, 3]


def test_qr_objects_are_exclusive():
    ts = tracks(("face", (0.0, 0.0, 0.5), 0.1), ("qr", (0.05, 0.0, 0.5), 0.05))
    assert both(ts) == [("face/0",), ("qr/1",)]


def test_at_most_one_verification_track_per_object():
    ts = tracks(
        ("face", (0.0, 0.0, 0.5), 0.1),
        ("verified_victim", (0.0, 0.05, 0.5), 0.3),
        ("false_victim", (0.05, 0.0, 0.5), 0.3),
    )
    chosen = both(ts)
    assert len(chosen) == 2
    assert all(sum(x.startswith(("verified", "false")) for x in c) == 1 for c in chosen)


def test_far_apart_tracks_form_separate_clusters_and_objects():
    ts = tracks(
        ("face", (0.0, 0.0, 0.0), 0.1),
        ("face", (10.0, 0.0, 0.0), 0.1),
        ("heat", (0.1, 0.0, 0.0), 0.3),
        ("heat", (10.1, 0.0, 0.0), 0.3),
    )
    assert len(clusters(RULES, ts)) == 2
    assert both(ts) == [("face/0", "heat/2"), ("face/1", "heat/3")]


def test_object_position_methods_eq_4_24_to_4_26():
    a = FusionTrack(0, "face/0", 0, (0.0, 0.0, 0.0), 0.1, 0.9, weight=1 / 0.1)
    b = FusionTrack(1, "heat/1", 1, (1.0, 0.0, 0.0), 0.4, 0.8, weight=1 / 0.4)
    pos, radius = weighted_mean([a, b])  # inverse radius weights (eq. 4.26)
    assert pos == pytest.approx((0.2, 0.0, 0.0))  # (10*0 + 2.5*1) / 12.5
    assert radius == pytest.approx((10 * 0.1 + 2.5 * 0.4) / 12.5)  # = 0.16, harmonic mean
    centre, r = circumscribed_sphere([a, b])
    assert centre == pytest.approx((0.5, 0.0, 0.0)) and r == pytest.approx(0.9)


def test_object_probability_methods_eq_4_27_4_28():
    ps = [0.9, 0.8, 0.5]
    assert probability_mean(ps) == pytest.approx(2.2 / 3)
    assert probability_max(ps) == 0.9
    # P = 0.9 + 0.1*0.8 + 0.02*0.5 = 0.99 = 1 - 0.1*0.2*0.5
    assert probability_combination(ps) == pytest.approx(0.99)
    assert probability_combination([0.6]) == pytest.approx(0.6)


def _two_heat_tracks(rules, x0, x1):
    return [
        FusionTrack(0, "heat/1", 0, (x0, 0.0, 0.0), 0.1, 0.9, 1.0),
        FusionTrack(1, "heat/2", 0, (x1, 0.0, 0.0), 0.1, 0.9, 1.0),
    ]


@pytest.mark.parametrize("p", [0.1, 0.2, 0.3, 0.7, 1 / 3])
@pytest.mark.parametrize("new", [0.0, 0.1, 0.3, 1.0])
@pytest.mark.parametrize("x", [0.1, 0.2, 0.3, 0.7, 1 / 3, 0.6, 0.9])
def test_search_priority_rounds_like_the_scores(p, new, x):
    # Regression: the estimate "score + p * empty slots" rounded one step above the
    # score the completion adds up to (0.2 -> 0.30000000000000004, p = 0.1), so a
    # complete hypothesis came out first and took a shared track out of order.
    for base in (0.0, 0.1, 0.2, 0.3):
        for face_slots in (1, 2, 3, 4):
            rules = FusionRules(
                ("heat", "face"),
                (2, face_slots),
                (True, False),
                (False, False),
                (False, False),
                p,
                new,
            )
            both(_two_heat_tracks(rules, base, base + x), rules)


def test_clusters_do_not_split_what_rounding_joins():
    # With penalty_no_feature 0 and a huge new-object penalty, a 5e-11 m distance
    # vanishes from the scores: the pair ties with the single tracks.
    rules = FusionRules(("heat",), (2,), (True,), (False,), (False,), 0.0, 1e6)
    assert both(_two_heat_tracks(rules, 0.0, 5e-11), rules) == [("heat/1",), ("heat/1", "heat/2")]


def test_the_pair_gate_keeps_a_false_face_beside_a_heated_hole_apart():
    # A heated hole (hole + heat blob) with a face in the wood grain 0.3 m away, and a
    # victim whose face sits 0.2 m above its body heat. With one fixed distance (the
    # thesis) the false face fuses with the heated hole's heat (face + heat + hole ->
    # victim); with the default profile's gate (score d / (r_a + r_b) <= 1.5) it stays
    # a face of its own, and the real victim keeps its heat.
    ts = tracks(
        ("face", (0.0, 0.3, 0.4), 0.07),
        ("heat", (0.0, 0.0, 0.4), 0.1),
        ("hole", (0.0, 0.0, 0.4), 0.12),
        ("face", (3.0, 0.0, 0.6), 0.07),
        ("heat", (3.0, 0.0, 0.4), 0.15),
    )
    thesis = both(ts)
    gated = FusionRules.from_config(load_config())
    assert gated.max_pair_score == 1.5
    default = both(ts, gated)
    by_first = {ids[0]: ids for ids in thesis}
    assert any({"face/0", "heat/2"} <= set(ids) for ids in by_first.values())
    assert ("face/0",) in default
    assert any({"face/1", "heat/3"} == set(ids) for ids in default)
