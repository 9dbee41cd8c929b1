"""Feature tracking (thesis 4.3, Algorithm 1, Figure 4.17)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.helpers import batch, config_with
from victimfusion import WorldModel, parse_message
from victimfusion.tracking.probability import sensor_update_eq_4_19
from victimfusion.tracking.tracker import FeatureTracker


def tracker(feature_type: str = "face", **overrides) -> FeatureTracker:
    cfg = config_with(**{feature_type: overrides}) if overrides else config_with()
    return FeatureTracker(feature_type, cfg.feature_types[feature_type])


def handle(t: FeatureTracker, msg: dict, occlusion=None):
    return t.handle(parse_message(msg), occlusion)


# ---------------------------------------------------------------- Figure 4.17
FIG_4_17_TRACKS = [
    (0.0, 0.0, 0.0),
    (1.0, 0.0, 0.0),
    (2.0, 0.0, 0.0),
    (3.0, 0.0, 0.0),
    (3.5, 0.0, 0.0),
]
# F1..F4; every radius 0.1, so score = distance / 0.2 (eq. 4.9)
FIG_4_17_FEATURES = [(2.06, 0.0, 0.0), (1.04, 0.0, 0.0), (3.0, 0.5, 0.0), (0.02, 0.0, 0.0)]


def test_figure_4_17_greedy_assignment():
    t = tracker("face")
    created = handle(t, batch(0.0, "face", [(p, 0.1) for p in FIG_4_17_TRACKS], fov=None)).created
    assert created == (1, 2, 3, 4, 5)  # T1..T5
    result = handle(t, batch(0.1, "face", [(p, 0.1) for p in FIG_4_17_FEATURES], fov=None))
    # h_{1,4} (score 0.1) first, then h_{2,2} (0.2), then h_{3,1} (0.3) ...
    assert list(result.assigned.items()) == [(3, 1), (1, 2), (0, 3)]
    # ... and F3 starts T6: it scores 2.5 against T4 and more against T5, worse than 1.5.
    assert result.created == (6,)
    by_id = {s.id: s for s in t.tracks(include_tentative=True)}
    assert by_id["face/1"].position == pytest.approx((0.01, 0.0, 0.0))  # mean of T1 and F4
    assert by_id["face/2"].position == pytest.approx((1.02, 0.0, 0.0))
    assert by_id["face/3"].position == pytest.approx((2.03, 0.0, 0.0))
    assert by_id["face/4"].position == pytest.approx((3.0, 0.0, 0.0))  # not assigned: unchanged
    assert by_id["face/6"].position == pytest.approx((3.0, 0.5, 0.0))
    assert by_id["face/1"].n_features == 2 and by_id["face/6"].n_features == 1


# Two tracks and two features on a line, every radius 0.1 (score = distance / 0.2):
#   F2 -> T1 0.50, F1 -> T1 0.60, F2 -> T2 0.75, F1 -> T2 1.85 (worse than "new track", 1.5)
GREEDY_TRAP_TRACKS = [((0.0, 0.0, 0.0), 0.1), ((0.25, 0.0, 0.0), 0.1)]
GREEDY_TRAP_FEATURES = [((-0.12, 0.0, 0.0), 0.1), ((0.1, 0.0, 0.0), 0.1)]  # F1, F2


def test_greedy_takes_the_best_hypothesis_first_even_when_the_total_suffers():
    # 7.1: the greedy choice is locally optimal. F2 takes T1 (0.5); F1 then has no
    # track left that beats 1.5 and starts a new one: total 2.0.
    t = tracker("face")
    handle(t, batch(0.0, "face", GREEDY_TRAP_TRACKS, fov=None))
    res = handle(t, batch(0.1, "face", GREEDY_TRAP_FEATURES, fov=None))
    assert res.assigned == {1: 1} and res.created == (3,)


def test_global_assignment_minimises_the_total_score():
    # F1 -> T1 (0.6) + F2 -> T2 (0.75) = 1.35 < 2.0
    t = tracker("face", assignment="global")
    handle(t, batch(0.0, "face", GREEDY_TRAP_TRACKS, fov=None))
    res = handle(t, batch(0.1, "face", GREEDY_TRAP_FEATURES, fov=None))
    assert res.assigned == {0: 1, 1: 2} and res.created == ()


def test_global_assignment_prefers_new_tracks_over_bad_pairs():
    t = tracker("face", assignment="global")
    handle(t, batch(0.0, "face", [((0.0, 0.0, 0.0), 0.1)], fov=None))
    res = handle(t, batch(0.1, "face", [((0.31, 0.0, 0.0), 0.1), ((5.0, 0, 0), 0.1)], fov=None))
    assert res.assigned == {} and res.created == (2, 3)  # 1.55 > 1.5


def test_new_track_score_is_the_gate():
    t = tracker("face", new_track_score=1.0)
    handle(t, batch(0.0, "face", [((0, 0, 0), 0.1)], fov=None))
    # 0.19 m away: score 0.95 < 1.0 -> assigned; 0.21 m: 1.05 -> new track
    assert handle(t, batch(0.1, "face", [((0.19, 0, 0), 0.1)], fov=None)).assigned == {0: 1}
    t2 = tracker("face", new_track_score=1.0)
    handle(t2, batch(0.0, "face", [((0, 0, 0), 0.1)], fov=None))
    assert handle(t2, batch(0.1, "face", [((0.21, 0, 0), 0.1)], fov=None)).created == (2,)


def test_qr_features_match_only_tracks_with_the_same_text():
    t = tracker("qr")
    handle(t, batch(0.0, "qr", [((1, 0, 0), 0.05, "VICTIM-1")], fov=None))
    res = handle(t, batch(0.1, "qr", [((1.0, 0.0, 0.0), 0.05, "VICTIM-2")], fov=None))
    assert res.assigned == {} and res.created == (2,)
    res = handle(t, batch(0.2, "qr", [((1.01, 0.0, 0.0), 0.05, "VICTIM-1")], fov=None))
    assert res.assigned == {0: 1}
    assert {s.text for s in t.tracks(include_tentative=True)} == {"VICTIM-1", "VICTIM-2"}


# ---------------------------------------------------------------- probabilities (4.3.2)
def test_sensor_probability_follows_eq_4_19_through_seen_and_unseen_updates():
    t = tracker("face")
    visible = (2.0, 0.0, 0.3)
    expected = 0.5
    # create (counts as seen), seen, seen, unseen, unseen, seen, unseen
    sequence = [True, True, True, False, False, True, False]
    for i, seen in enumerate(sequence):
        feats = [(visible, 0.1)] if seen else []
        handle(t, batch(0.1 * i, "face", feats))
        expected = sensor_update_eq_4_19(expected, 0.7 if seen else 0.4)
        (snap,) = t.tracks(include_tentative=True)
        assert snap.probability == pytest.approx(expected, rel=1e-12)
    # the first numbers worked by hand: 0.5 -> 0.7 -> 0.49 / 0.58
    assert sensor_update_eq_4_19(0.5, 0.7) == pytest.approx(0.7)
    assert sensor_update_eq_4_19(0.7, 0.7) == pytest.approx(0.8448275862068966)
    assert snap.n_features == 4 and snap.n_visible == 7


def test_sensor_probability_does_not_stick_at_one_after_a_long_run():
    t = tracker("face")
    for i in range(2000):
        handle(t, batch(0.1 * i, "face", [((2.0, 0.0, 0.3), 0.1)]))
    # seen 2000 times, then unseen: eq. 4.19 in floating point would be stuck at 1.0
    for i in range(2000, 2005):
        handle(t, batch(0.1 * i, "face", []))
    lo = t.table.log_odds[0]
    assert lo == pytest.approx(2000 * math.log(0.7 / 0.3) + 5 * math.log(0.4 / 0.6))


def test_probability_clamp_lets_a_long_seen_track_change_its_mind():
    t = tracker("face", probability_clamp=[0.05, 0.97])
    for i in range(200):
        handle(t, batch(0.1 * i, "face", [((2.0, 0.0, 0.3), 0.1)]))
    assert t.tracks()[0].probability == pytest.approx(0.97)
    n_unseen = 0
    while len(t) and n_unseen < 100:
        handle(t, batch(100 + n_unseen, "face", []))
        n_unseen += 1
    # from 0.97 down below 0.1 needs log(0.97/0.03 * 9) / log(1.5) = 14 unseen updates
    assert n_unseen == 14


def test_detection_rate_is_features_over_visible():
    t = tracker("face", probability_method="detection_rate", deletion_threshold=0.0)
    pattern = [True, False, True, False, False]  # 2 features in 5 visible updates
    for i, seen in enumerate(pattern):
        handle(t, batch(0.1 * i, "face", [((2.0, 0.0, 0.3), 0.1)] if seen else []))
    (snap,) = t.tracks(include_tentative=True)
    assert (snap.n_features, snap.n_visible) == (2, 5)
    assert snap.probability == pytest.approx(2 / 5)  # eq. 4.18


def test_track_below_deletion_threshold_is_deleted():
    t = tracker("face")
    handle(t, batch(0.0, "face", [((2.0, 0.0, 0.3), 0.1)]))  # 0.7
    deleted_after = None
    for i in range(1, 20):
        res = handle(t, batch(0.1 * i, "face", []))
        if res.deleted:
            deleted_after = i
            break
    # 0.7 -> odds 7/3 * (2/3)^n < 1/9  <=>  n > log(21) / log(1.5) = 7.5
    assert deleted_after == 8 and len(t) == 0


def test_tracks_outside_the_field_of_view_keep_their_probability():
    t = tracker("face")
    handle(t, batch(0.0, "face", [((2.0, 0.0, 0.3), 0.1)]))
    behind = (-1.0, 0.0, 0.3)
    far = (9.0, 0.0, 0.3)
    wide = (2.0, 3.0, 0.3)  # 56 degrees to the side of a 58 degree frustum
    for p in (behind, far, wide):
        handle(t, batch(0.0, "face", [(p, 0.1)], fov=None))
    for i in range(5):
        handle(t, batch(1.0 + i, "face", []))
    probs = {s.position: s.probability for s in t.tracks(include_tentative=True)}
    assert probs[(2.0, 0.0, 0.3)] < 0.7  # visible and unseen: decays
    for p in (behind, far, wide):
        assert probs[p] == pytest.approx(0.7)  # never in view


def test_sphere_field_of_view():
    t = tracker("heat")
    handle(t, batch(0.0, "heat", [((1.0, 0.0, 0.0), 0.3), ((3.0, 0.0, 0.0), 0.3)], fov=None))
    handle(
        t, batch(1.0, "heat", [], sensor_position=(0, 0, 0), fov={"kind": "sphere", "radius": 2.0})
    )
    probs = sorted((s.position[0], s.probability) for s in t.tracks(include_tentative=True))
    assert probs[0][1] < 0.7 and probs[1][1] == pytest.approx(0.7)


def test_occlusion_hook_keeps_hidden_tracks_from_being_unseen():
    seen_calls = []

    def behind_wall(sensor, points):
        seen_calls.append(points.copy())
        return points[:, 0] < 1.5  # a wall at x = 1.5

    t = tracker("face")
    handle(t, batch(0.0, "face", [((1.0, 0.0, 0.3), 0.1), ((2.0, 0.0, 0.3), 0.1)]))
    for i in range(3):
        handle(t, batch(1.0 + i, "face", []), occlusion=behind_wall)
    probs = {s.position[0]: s.probability for s in t.tracks(include_tentative=True)}
    assert probs[1.0] < 0.7 and probs[2.0] == pytest.approx(0.7)
    assert len(seen_calls) == 3 and seen_calls[0].shape == (2, 3)


# ---------------------------------------------------------------- positions (4.3.1)
def test_mean_position_and_radius_eq_4_10_4_11():
    t = tracker("face")
    feats = [((1.0, 0.0, 0.0), 0.1), ((1.02, 0.01, 0.0), 0.12), ((0.99, -0.01, 0.03), 0.08)]
    for i, f in enumerate(feats):
        handle(t, batch(0.1 * i, "face", [f]))
    (snap,) = t.tracks()
    assert snap.position == pytest.approx(tuple(np.mean([f[0] for f in feats], axis=0)))
    assert snap.radius == pytest.approx(np.mean([f[1] for f in feats]))


def test_mean_is_numerically_sound_over_a_long_run():
    t = tracker("face")
    rng = np.random.default_rng(7)
    centre = np.array([9e5 + 0.123456789, -3.0, 0.5])
    noise = rng.normal(0.0, 0.01, size=(20000, 3))
    for i, n in enumerate(noise):
        handle(t, batch(float(i), "face", [(tuple(centre + n), 0.1)], fov=None))
    (snap,) = t.tracks()
    assert np.allclose(snap.position, centre + noise.mean(axis=0), atol=1e-7)


def test_static_kalman_filter_eq_4_12_to_4_17():
    var = 0.04
    t = tracker("face", position_method="kalman", kalman_measurement_variance=var)
    zs = [((1.0, 0.0, 0.0), 0.1), ((1.1, 0.0, 0.0), 0.2), ((0.9, 0.3, 0.0), 0.15)]
    x = np.array([1.0, 0.0, 0.0, 0.1])  # eq. 4.12
    p = np.ones(4)  # P_0 = I
    for i, (pos, r) in enumerate(zs):
        handle(t, batch(0.1 * i, "face", [(pos, r)], fov=None))
        if i == 0:
            continue
        k = p / (p + var)  # eq. 4.15
        x = x + k * (np.array([*pos, r]) - x)  # eq. 4.16
        p = (1 - k) * p  # eq. 4.17
    (snap,) = t.tracks()
    assert snap.position == pytest.approx(tuple(x[:3]))
    assert snap.radius == pytest.approx(x[3])
    assert t.table.kalman_variance[0] == pytest.approx(p)


def test_static_position_keeps_the_first_feature():
    t = tracker("face", position_method="static")
    for i, x in enumerate([1.0, 1.05, 0.95]):
        handle(t, batch(0.1 * i, "face", [((x, 0.0, 0.0), 0.1 + 0.01 * i)], fov=None))
    (snap,) = t.tracks()
    assert snap.position == (1.0, 0.0, 0.0) and snap.radius == 0.1


# ---------------------------------------------------------------- life cycle
def test_tentative_until_min_features():
    wm = WorldModel()
    f = [((2.0, 0.0, 0.3), 0.1)]
    wm.handle(batch(0.0, "face", f))
    wm.handle(batch(0.1, "face", f))
    assert wm.tracks() == [] and wm.objects() == []  # 2 < 3 features: tentative
    assert len(wm.tracks(include_tentative=True)) == 1
    wm.handle(batch(0.2, "face", f))
    assert [t.id for t in wm.tracks()] == ["face/1"]
    assert wm.objects() == []  # reading never fuses: the next cycle is due at 1.0 s
    assert wm.flush().objects is not None
    assert [o.type for o in wm.objects()] == ["face"]


def test_single_false_detection_never_becomes_an_object():
    wm = WorldModel()
    wm.handle(batch(0.0, "face", [((2.0, 0.5, 0.3), 0.1)]))
    for i in range(1, 12):
        wm.handle(batch(0.1 * i, "face", []))
        assert wm.objects() == []
    assert wm.tracks(include_tentative=True) == []  # deleted after 8 unseen updates


def test_a_failing_occlusion_test_loses_no_track():
    from victimfusion.errors import GeometryError

    def broken(sensor, points):
        raise GeometryError("ray start below the floor")

    t = tracker("face")
    handle(t, batch(0.0, "face", [((2.0, 0.0, 0.3), 0.1)]))
    res = handle(t, batch(1.0, "face", []), occlusion=broken)
    assert res.unseen == () and "occlusion test failed" in res.warnings[0]
    assert t.tracks(include_tentative=True)[0].probability == pytest.approx(0.7)


def test_tentative_tracks_expire_after_the_timeout_and_counted_ones_stay():
    from tests.helpers import batch as make_batch
    from victimfusion.world import WorldModel

    wm = WorldModel()
    # a single false detection the robot never sees again (no fov: never "unseen")
    wm.handle(make_batch(0.0, "face", [((9.0, 9.0, 0.4), 0.1)], fov=None))
    for i in range(3):  # a confirmed track
        wm.handle(make_batch(0.1 * i, "face", [((2.0, 0.0, 0.4), 0.1)], fov=None))
    wm.handle(make_batch(59.0, "face", [], fov=None))
    assert len(wm.tracks(include_tentative=True)) == 2
    update = wm.handle(make_batch(60.5, "face", [], fov=None))
    assert update.batch.deleted == (1,)
    assert [t.id for t in wm.tracks(include_tentative=True)] == ["face/2"]


def test_tentative_timeout_null_keeps_tentative_tracks(default_config):
    from tests.helpers import batch as make_batch
    from tests.helpers import config_with
    from victimfusion.world import WorldModel

    wm = WorldModel(config_with(face={"tentative_timeout": None}))
    wm.handle(make_batch(0.0, "face", [((9.0, 9.0, 0.4), 0.1)], fov=None))
    wm.handle(make_batch(3000.0, "face", [], fov=None))
    assert len(wm.tracks(include_tentative=True)) == 1


def test_qr_tracks_are_matched_through_the_text_index_as_by_comparing_every_text():
    # The text index replaced comparing a feature with every track; a brute-force
    # tracker that compares all pairs must give the same tracks, also after deletions.
    import numpy as np

    from tests.helpers import batch as make_batch
    from victimfusion import load_config
    from victimfusion.messages import parse_message

    class BruteForce(FeatureTracker):
        def _candidate_pairs_by_text(self, features, positions, radii):
            t = self.table
            f_idx, rows = np.nonzero(np.ones((len(features), len(t)), dtype=bool))
            d = np.linalg.norm(positions[f_idx] - t.position[rows], axis=1)
            scores = d / (t.radius[rows] + radii[f_idx])
            same = np.array(
                [features[f].text == t.text[r] for f, r in zip(f_idx, rows, strict=True)],
                dtype=bool,
            )
            keep = same & (scores < self.config.new_track_score)
            return f_idx[keep], rows[keep], scores[keep]

    cfg = load_config().feature_types["qr"]
    fast, slow = FeatureTracker("qr", cfg), BruteForce("qr", cfg)
    rng = np.random.default_rng(7)
    for i in range(120):
        feats = [
            ((float(rng.integers(0, 4)), 1.0, 0.5), 0.05, f"code{rng.integers(0, 5)}")
            for _ in range(rng.integers(0, 4))
        ]
        msg = parse_message(make_batch(0.5 * i, "qr", feats, sensor_position=(0, 1, 0.5)))
        a, b = fast.handle(msg), slow.handle(msg)
        assert a == b
        assert [s.to_dict() for s in fast.tracks(True)] == [s.to_dict() for s in slow.tracks(True)]
    assert sum(len(v) for v in fast._by_text.values()) == len(fast.table)
