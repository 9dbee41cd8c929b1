"""Clusters bounded by what can fuse: each pair with its own radii and spreads.

The production search splits tracks into clusters and searches each on its
own; that is exact only if no hypothesis that could be chosen (score <= U)
spans two clusters. These tests check that against the literal Algorithm 2's
hypotheses, with the rules of both bundled profiles (the thesis' metres; the
default profile's Mahalanobis cost and pair gate) on scenes spread wider than
the reach, with wide verification tracks among them.
"""

from __future__ import annotations

from dataclasses import replace

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from victimfusion import load_config
from victimfusion.fusion.hypothesis import FusionRules, FusionTrack
from victimfusion.fusion.literal import enumerate_hypotheses, fuse_literal
from victimfusion.fusion.search import clusters, fuse

PROFILES = {p: FusionRules.from_config(load_config(profile=p)) for p in ("thesis", "default")}


@st.composite
def profile_scenes(draw):
    """The rules of a bundled profile and 1-7 tracks over up to 12 m, some far apart."""
    profile = draw(st.sampled_from(sorted(PROFILES)))
    rules = PROFILES[profile]
    if draw(st.booleans()):  # the default profile's costs without its pair gate
        rules = replace(rules, max_pair_score=None)
    side = draw(st.sampled_from([1.0, 3.0, 6.0, 12.0]))
    coord = st.floats(0.0, side, allow_nan=False).map(lambda c: round(c, 3))
    n = draw(st.integers(1, 7))
    specs = []
    for _ in range(n):
        k = draw(st.integers(0, len(rules.type_names) - 1))
        if specs and draw(st.integers(0, 3)) == 0:
            p = draw(st.sampled_from(specs))[1]
        else:
            p = (draw(coord), draw(coord), draw(st.sampled_from([0.0, 0.5])))
        wide = rules.verification[k] or rules.type_names[k] == "co2"
        radius = draw(st.sampled_from([0.5, 1.0, 2.5] if wide else [0.03, 0.1, 0.2, 0.35]))
        variances = [0.0, 1e-4, 0.01, 0.25, 4.0] if wide else [0.0, 1e-4, 0.01]
        variance = draw(st.sampled_from(variances))
        specs.append((k, p, radius, variance))
    specs.sort(key=lambda s: s[0])
    tracks = [
        FusionTrack(key=i, id=f"{rules.type_names[k]}/{i}", type_index=k, position=p,
                    radius=r, probability=0.9, weight=1.0 / r, variance=v)
        for i, (k, p, r, v) in enumerate(specs)
    ]
    return rules, tracks


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(profile_scenes())
def test_no_choosable_hypothesis_spans_two_clusters_in_either_profile(scene):
    rules, tracks = scene
    groups = [{t.key for t in g} for g in clusters(rules, tracks)]
    assert sorted(k for g in groups for k in g) == [t.key for t in tracks]
    bound = rules.singleton_score()
    for h in enumerate_hypotheses(rules, tracks):
        if h.score <= bound:
            keys = {t.key for t in h.tracks}
            assert sum(bool(keys & g) for g in groups) == 1


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(profile_scenes())
def test_production_fusion_equals_the_literal_algorithm_2_in_either_profile(scene):
    rules, tracks = scene
    literal = fuse_literal(rules, tracks)
    production = fuse(rules, tracks)
    assert [h.key for h in production] == [h.key for h in literal]
    assert [h.score for h in production] == [h.score for h in literal]


def _track(key, name, position, radius, variance=0.0):
    rules = PROFILES["default"]
    return FusionTrack(key=key, id=f"{name}/{key}", type_index=rules.type_names.index(name),
                       position=position, radius=radius, probability=0.9, weight=1.0 / radius,
                       variance=variance)


def test_a_wide_verification_track_does_not_join_far_tracks_of_others():
    # Two victims 3 m apart and an operator's verification (radius 2 m, as from a
    # coarse click) 20 m away: the verification's spread would give everyone a 10 m
    # reach; per pair, the two victims stay two clusters and the verification alone.
    rules = PROFILES["default"]
    tracks = [
        _track(0, "face", (0.0, 0.0, 0.5), 0.1),
        _track(1, "face", (3.0, 0.0, 0.5), 0.1),
        _track(2, "heat", (0.1, 0.0, 0.5), 0.2),
        _track(3, "heat", (3.1, 0.0, 0.5), 0.2),
        _track(4, "verified_victim", (20.0, 0.0, 0.5), 2.0, 1.0),
    ]
    groups = sorted(sorted(t.key for t in g) for g in clusters(rules, tracks))
    assert groups == [[0, 2], [1, 3], [4]]
    assert [h.key for h in fuse(rules, tracks)] == [h.key for h in fuse_literal(rules, tracks)]


def test_two_verification_tracks_never_join_each_other():
    rules = PROFILES["default"]
    tracks = [
        _track(0, "verified_victim", (0.0, 0.0, 0.5), 1.0),
        _track(1, "false_victim", (0.5, 0.0, 0.5), 1.0),
    ]
    assert len(clusters(rules, tracks)) == 2
