"""Fusion with uncertainty: the Mahalanobis cost and per-pair distances (beyond eq. 4.21).

The production search must stay exactly the literal Algorithm 2 with these
costs (the property test), and the thesis profile keeps its metres.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.test_properties import fusion_scenes
from victimfusion import load_config
from victimfusion.config import config_from_mapping
from victimfusion.errors import ConfigError
from victimfusion.fusion.hypothesis import FusionRules, FusionTrack, add_cost, new_object
from victimfusion.fusion.literal import enumerate_hypotheses, fuse_literal
from victimfusion.fusion.search import clusters, fuse

THESIS = FusionRules.from_config(load_config(profile="thesis"))
NAMES = THESIS.type_names
K = {n: k for k, n in enumerate(NAMES)}


def track(key, ftype, pos, radius, variance=0.0):
    return FusionTrack(key, f"{ftype}/{key}", K[ftype], pos, radius, 0.9, 1.0 / radius, variance)


def ids(hypotheses):
    return [tuple(t.id for t in h.tracks) for h in hypotheses]


def both(rules, ts):
    literal = fuse_literal(rules, ts)
    production = fuse(rules, ts)
    assert ids(production) == ids(literal)
    assert [h.score for h in production] == [h.score for h in literal]
    return ids(literal)


def test_the_thesis_profile_keeps_the_distance_in_metres():
    assert THESIS.cost_method == "distance" and THESIS.pair_distance is None
    face = track(0, "face", (0.0, 0.0, 0.0), 0.1)
    heat = track(1, "heat", (0.3, 0.4, 0.0), 0.2, variance=0.5)
    assert add_cost(THESIS, new_object(THESIS, face), heat) == pytest.approx(0.5)


def test_mahalanobis_cost_in_standard_deviations():
    rules = replace(THESIS, cost_method="mahalanobis", mahalanobis_gate=2.0)
    face = track(0, "face", (0.0, 0.0, 0.6), 0.07, variance=0.0004)
    heat = track(1, "heat", (0.0, 0.0, 0.4), 0.15, variance=0.0002)
    sigma = math.sqrt(0.0004 + 0.07**2 + 0.0002 + 0.15**2)
    cost = add_cost(rules, new_object(rules, face), heat)
    assert cost == pytest.approx(0.5 * (0.2 / sigma) / 2.0)


def test_mahalanobis_fuses_a_victim_and_keeps_a_false_face_off_a_heat_reflection():
    # A victim's face 0.2 m above its body heat (radii 0.07, 0.15: 1.2 sigma) fuses;
    # a wood-grain face 0.45 m below a heat reflection on a wall (radii 0.08, 0.15:
    # 2.6 sigma, beyond the gate of 2) stays a face of its own. The thesis' fixed
    # 0.5 m fuses both.
    ts = [
        track(0, "face", (0.0, 0.0, 0.6), 0.07, 0.0005),
        track(1, "face", (3.0, 0.0, 0.2), 0.08, 0.003),
        track(2, "heat", (0.0, 0.0, 0.4), 0.15, 0.0002),
        track(3, "heat", (3.0, 0.0, 0.65), 0.15, 0.0002),
    ]
    rules = replace(THESIS, cost_method="mahalanobis", mahalanobis_gate=2.0)
    assert ("face/0", "heat/2") in both(rules, ts)
    assert ("face/1",) in both(rules, ts) and ("heat/3",) in both(rules, ts)
    assert ("face/1", "heat/3") in both(THESIS, ts)


def test_a_well_observed_track_gates_tighter_than_a_new_one():
    rules = replace(THESIS, cost_method="mahalanobis", mahalanobis_gate=2.0)
    heat = track(1, "heat", (0.35, 0.0, 0.0), 0.02, 0.0)
    sure = track(0, "face", (0.0, 0.0, 0.0), 0.02, 0.0001)
    unsure = replace(sure, variance=0.05)
    assert add_cost(rules, new_object(rules, sure), heat) > rules.penalty_no_feature
    assert add_cost(rules, new_object(rules, unsure), heat) < rules.penalty_no_feature


def test_pair_distances_from_the_config_are_symmetric_and_override_the_cost():
    cfg = load_config(profile="thesis").model_dump(mode="json")
    cfg["fusion"]["pair_distances"] = {"heat": {"hole": 0.2}}
    cfg["fusion"]["cost"] = {"method": "mahalanobis", "gate": 3.0}
    rules = FusionRules.from_config(config_from_mapping(cfg))
    assert rules.pair_distance[K["hole"]][K["heat"]] == 0.2
    assert rules.pair_distance[K["heat"]][K["hole"]] == 0.2
    assert rules.pair_distance[K["face"]][K["heat"]] is None
    hole = track(0, "hole", (0.0, 0.0, 0.0), 0.1)
    heat = track(1, "heat", (0.1, 0.0, 0.0), 0.1)
    # a heated hole's heat 0.1 m off costs half an empty slot: 0.5 * 0.1 / 0.2
    assert add_cost(rules, new_object(rules, heat), hole) == pytest.approx(0.25)
    assert ("heat/1", "hole/0") in both(rules, [heat, hole])
    far = replace(hole, position=(0.3, 0.0, 0.0))
    assert ("hole/0",) in both(rules, [heat, far])


@pytest.mark.parametrize(
    ("fusion", "needle"),
    [
        ({"pair_distances": {"heat": {"smell": 0.2}}}, "unknown feature type 'smell'"),
        ({"pair_distances": {"heat": {"heat": 0.2}}}, "two feature types"),
        ({"pair_distances": {"heat": {"hole": -1}}}, "pair_distances"),
        ({"cost": {"method": "mahalanobis", "gate": 0}}, "gate"),
        ({"cost": {"method": "manhattan"}}, "cost"),
    ],
)
def test_bad_fusion_costs_are_named_errors(fusion, needle):
    cfg = load_config(profile="thesis").model_dump(mode="json")
    cfg["fusion"].update(fusion)
    with pytest.raises(ConfigError, match=needle):
        config_from_mapping(cfg)


@st.composite
def uncertain_scenes(draw):
    rules, tracks = draw(fusion_scenes())
    n = len(rules.type_names)
    method = draw(st.sampled_from(["distance", "mahalanobis", "mahalanobis"]))
    gate = draw(st.sampled_from([0.5, 1.0, 2.0, 3.0, 1 / 3]))
    pair = None
    if draw(st.booleans()):
        d = st.sampled_from([None, None, 0.1, 0.25, 0.5, 1 / 3, 2.0])
        upper = {(a, b): draw(d) for a in range(n) for b in range(a + 1, n)}
        pair = tuple(
            tuple(None if a == b else upper[min(a, b), max(a, b)] for b in range(n))
            for a in range(n)
        )
    rules = replace(rules, cost_method=method, mahalanobis_gate=gate, pair_distance=pair)
    var = st.sampled_from([0.0, 0.0001, 0.001, 0.01, 0.04, 0.25])
    tracks = [replace(t, variance=draw(var)) for t in tracks]
    return rules, tracks


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(uncertain_scenes())
def test_production_fusion_with_uncertainty_equals_the_literal_algorithm_2(scene):
    rules, tracks = scene
    literal = fuse_literal(rules, tracks)
    production = fuse(rules, tracks)
    assert [h.key for h in production] == [h.key for h in literal]
    assert [h.score for h in production] == [h.score for h in literal]
    held = {t.key for h in literal for t in h.tracks}
    assert held == {t.key for t in tracks}


@settings(max_examples=200, deadline=None)
@given(uncertain_scenes())
def test_every_cost_bounds_the_distance_the_clusters_rely_on(scene):
    # no hypothesis that could be chosen (score <= U) spans two clusters
    rules, tracks = scene
    groups = [{t.key for t in g} for g in clusters(rules, tracks)]
    for h in enumerate_hypotheses(rules, tracks):
        if h.score <= rules.singleton_score():
            keys = {t.key for t in h.tracks}
            assert sum(bool(keys & g) for g in groups) == 1


def test_the_codes_of_one_qr_sheet_stay_one_object_with_the_mahalanobis_cost():
    # Regression (ideal, Figure 4.19): two well-observed codes 0.14 m apart on one sheet
    # are 2.1 sigma apart; they are two things of one object, so the second costs metres.
    rules = replace(FusionRules.from_config(load_config()), cost_method="mahalanobis")
    a = track(0, "qr", (1.28, -0.42, 0.4), 0.03, 1e-5)
    b = track(1, "qr", (1.28, -0.28, 0.4), 0.06, 1e-5)
    assert add_cost(rules, new_object(rules, a), b) == pytest.approx(0.14)
    assert both(rules, [a, b]) == [("qr/0", "qr/1")]
