"""Property tests (hypothesis) of tracking and fusion invariants."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.helpers import batch, config_with
from victimfusion import MessageError, WorldModel, parse_message
from victimfusion.fusion.hypothesis import FusionRules, FusionTrack
from victimfusion.fusion.literal import fuse_literal
from victimfusion.fusion.search import fuse
from victimfusion.tracking import assignment as tracker_module
from victimfusion.tracking.tracker import FeatureTracker

coord = st.floats(min_value=-1.5, max_value=1.5, allow_nan=False).map(lambda c: round(c, 3))
radius = st.floats(min_value=0.02, max_value=0.6, allow_nan=False).map(lambda r: round(r, 3))


@st.composite
def fusion_scenes(draw):
    """Random rules over 1-4 feature types and 1-7 tracks in a small area.

    Penalties that are not exact in binary (0.1, 1/3) and large new-object
    penalties make rounding matter; coincident and grid-aligned tracks make ties.
    """
    n_types = draw(st.integers(1, 4))
    slots = tuple(draw(st.integers(1, 3)) for _ in range(n_types))
    shared = tuple(draw(st.booleans()) for _ in range(n_types))
    exclusive = tuple(draw(st.booleans()) for _ in range(n_types))
    verification = tuple(
        draw(st.booleans()) and not shared[k] and slots[k] == 1 for k in range(n_types)
    )
    rules = FusionRules(
        type_names=tuple(f"t{k}" for k in range(n_types)),
        slots=slots,
        shared=shared,
        exclusive=exclusive,
        verification=verification,
        penalty_no_feature=draw(st.sampled_from([0.0, 0.1, 0.2, 0.3, 1 / 3, 0.5, 0.7, 1.0, 2.0])),
        penalty_new_object=draw(st.sampled_from([0.0, 0.1, 1 / 3, 1.0, 7.0, 100.0])),
        max_pair_score=draw(st.sampled_from([None, None, 0.5, 1.0, 1.5, 3.0])),
    )
    n = draw(st.integers(1, 7))
    grid = draw(st.sampled_from([None, 0.1, 0.25, 1 / 3]))
    point = (
        st.tuples(coord, coord, coord)
        if grid is None
        else st.tuples(*[st.integers(-3, 3).map(lambda i, g=grid: i * g)] * 3)
    )
    specs = []
    for _ in range(n):
        k = draw(st.integers(0, n_types - 1))
        if specs and draw(st.integers(0, 3)) == 0:
            p = draw(st.sampled_from(specs))[1]  # coincident with another track
        else:
            p = draw(point)
        specs.append((k, p, draw(radius)))
    specs.sort(key=lambda s: s[0])
    method = draw(st.sampled_from(["sphere", "inverse_radius", "weighted"]))
    weights = [draw(st.sampled_from([0.5, 1.0, 2.0, 10.0])) for _ in range(n_types)]
    tracks = [
        FusionTrack(
            key=i,
            id=f"t{k}/{i}",
            type_index=k,
            position=p,
            radius=r,
            probability=0.9,
            weight={"sphere": 1.0, "inverse_radius": 1.0 / r}.get(method, weights[k]),
        )
        for i, (k, p, r) in enumerate(specs)
    ]
    return rules, tracks


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(fusion_scenes())
def test_production_fusion_equals_the_literal_algorithm_2(scene):
    rules, tracks = scene
    literal = fuse_literal(rules, tracks)
    production = fuse(rules, tracks)
    assert [h.key for h in production] == [h.key for h in literal]
    assert [h.score for h in production] == [h.score for h in literal]
    # every track ends up in some object, and a non-shared one in exactly one
    held = [t.key for h in literal for t in h.tracks]
    assert set(held) == {t.key for t in tracks}
    for t in tracks:
        if not rules.shared[t.type_index]:
            assert held.count(t.key) == 1


features_strategy = st.lists(
    st.tuples(st.tuples(coord, coord, st.just(0.3)), radius), min_size=0, max_size=8
)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(features_strategy, min_size=1, max_size=12),
    st.sampled_from(["greedy", "global"]),
    st.sampled_from(["sensor", "detection_rate"]),
)
def test_tracking_invariants(frames, assignment, probability_method):
    cfg = config_with(face={"assignment": assignment, "probability_method": probability_method})
    t = FeatureTracker("face", cfg.feature_types["face"])
    for i, feats in enumerate(frames):
        n_before = len(t)
        res = t.handle(parse_message(batch(0.1 * i, "face", feats, sensor_position=(-2, 0, 0.3))))
        # no feature is assigned to two tracks, no track gets two features
        assert len(set(res.assigned.values())) == len(res.assigned)
        assert all(0 <= f < len(feats) for f in res.assigned)
        # every feature is either assigned or starts a track
        assert len(res.assigned) + len(res.created) == len(feats)
        assert len(t) == n_before + len(res.created) - len(res.deleted) - len(res.merged)
        p = t.table.probability
        assert np.all((p >= 0.0) & (p <= 1.0)) and not np.isnan(p).any()
        assert np.all(t.table.n_features <= t.table.n_visible)


bad_values = st.sampled_from(
    [
        float("nan"),
        float("inf"),
        1e308,
        -1.0,
        0.0,
        1.0,
        2.0,
        "x",
        None,
        [],
        {},
        [1.0, 2.0],
        [1e308, 0.0, 0.0],
    ]
)
fields = st.sampled_from(
    [
        "stamp",
        "p_seen",
        "p_unseen",
        "feature_type",
        "features.0.radius",
        "features.0.position",
        "sensor.position",
        "sensor.orientation",
        "sensor.fov.max_range",
        "sensor.fov.h_fov_deg",
    ]
)


@settings(max_examples=150, deadline=None)
@given(fields, bad_values)
def test_a_malformed_message_never_changes_state(field, value):
    wm = WorldModel()
    for i in range(4):
        wm.handle(batch(0.1 * i, "face", [((2.0, 0.0, 0.3), 0.1)]))
    msg = batch(1.0, "face", [((2.0, 0.0, 0.3), 0.1)])
    bad = copy.deepcopy(msg)
    *path, last = field.split(".")
    node = bad
    for part in path:
        node = node[int(part)] if part.isdigit() else node[part]
    node[last] = value
    before = (wm.tracks(include_tentative=True), wm.objects(), wm.stamp, wm.n_handled)
    try:
        wm.handle(bad)
    except MessageError:
        after = (wm.tracks(include_tentative=True), wm.objects(), wm.stamp, wm.n_handled)
        assert after == before
    else:
        # the value happened to be valid there (e.g. stamp 2.0): then it was handled normally
        assert all(math.isfinite(c) for t in wm.tracks() for c in t.position)


@settings(max_examples=150, deadline=None)
@given(
    st.lists(st.tuples(st.tuples(coord, coord, st.just(0.0)), radius), min_size=1, max_size=8),
    st.lists(st.tuples(st.tuples(coord, coord, st.just(0.0)), radius), min_size=1, max_size=8),
)
def test_global_assignment_reaches_the_minimum_total_score(tracks, features):
    from scipy.optimize import linear_sum_assignment

    cfg = config_with(face={"assignment": "global"})
    t = FeatureTracker("face", cfg.feature_types["face"])
    t.handle(parse_message(batch(0.0, "face", tracks, fov=None)))
    pos = np.array([f[0] for f in features], dtype=float)
    rad = np.array([f[1] for f in features], dtype=float)
    feats = parse_message(batch(0.1, "face", features, fov=None)).features
    s_new = cfg.feature_types["face"].new_track_score
    d = np.linalg.norm(pos[:, None, :] - t.table.position[None, :, :], axis=2)
    score = d / (t.table.radius[None, :] + rad[:, None])  # eq. 4.9, every pair

    def total(pairs):
        assert len({f for f, _ in pairs}) == len(pairs) == len({r for _, r in pairs})
        return sum(score[f, r] for f, r in pairs) + s_new * (len(features) - len(pairs))

    def assign():
        pairs = t._candidate_pairs(feats, pos, rad)
        return t.assignment.assign(*pairs, len(feats), len(t.table), s_new)

    # the reference: one dense assignment over all features, all tracks and "new track"
    m, n = score.shape
    cost = np.full((m, n + m), 1e9)
    cost[:, :n] = np.where(score < s_new, score, 1e9)
    cost[np.arange(m), n + np.arange(m)] = s_new
    r_f, r_c = linear_sum_assignment(cost)
    reference = cost[r_f, r_c].sum()
    assert total(assign()) == pytest.approx(reference, abs=1e-9)
    # ... also through the split into groups of linked features and tracks (large batches)
    small = tracker_module._SMALL_ASSIGNMENT
    try:
        tracker_module._SMALL_ASSIGNMENT = 0
        assert total(assign()) == pytest.approx(reference, abs=1e-9)
    finally:
        tracker_module._SMALL_ASSIGNMENT = small


@st.composite
def changing_scenes(draw):
    """Rules, and the tracks of two fusion cycles: islands 20 m apart, some changed between."""
    rules, _ = draw(fusion_scenes())
    n_types = len(rules.type_names)
    islands = draw(st.integers(1, 4))
    track_spec = st.tuples(
        st.integers(0, n_types - 1), st.tuples(coord, coord, coord), radius,
        st.sampled_from([0.6, 0.9]),
    )
    first = [
        (k, (p[0] + 20.0 * i, p[1], p[2]), r, pr, f"a{i}/{j}")
        for i in range(islands)
        for j, (k, p, r, pr) in enumerate(draw(st.lists(track_spec, min_size=1, max_size=5)))
    ]
    second = []
    for k, p, r, pr, name in first:
        change = draw(st.sampled_from(["keep", "keep", "move", "probability", "drop"]))
        if change == "move":
            p = (p[0] + draw(st.sampled_from([0.05, -0.3, 0.7])), p[1], p[2])
        elif change == "probability":
            pr = 0.5
        if change != "drop":
            second.append((k, p, r, pr, name))
    for n, (k, p, r, pr) in enumerate(draw(st.lists(track_spec, max_size=3))):
        island = draw(st.integers(0, islands - 1))
        second.append((k, (p[0] + 20.0 * island, p[1], p[2]), r, pr, f"new/{n}"))

    def as_tracks(specs):
        specs = sorted(specs, key=lambda s: s[0])  # type order, then age (stable)
        return [
            FusionTrack(key=i, id=name, type_index=k, position=p, radius=r, probability=pr,
                        weight=1.0 / r)
            for i, (k, p, r, pr, name) in enumerate(specs)
        ]

    return rules, as_tracks(first), as_tracks(second)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(changing_scenes())
def test_incremental_fusion_equals_a_full_fusion(scene):
    from victimfusion.fusion.search import FusionCache

    rules, first, second = scene
    cache = FusionCache()
    assert [h.key for h in fuse(rules, first, cache)] == [h.key for h in fuse(rules, first)]
    incremental = fuse(rules, second, cache)
    full = fuse(rules, second)
    assert [(h.key, h.score) for h in incremental] == [(h.key, h.score) for h in full]
    assert [[t.id for t in h.tracks] for h in incremental] == [
        [t.id for t in h.tracks] for h in full
    ]
