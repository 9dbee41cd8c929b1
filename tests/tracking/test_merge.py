"""Track merging: two tracks of one thing become the older one (default profile)."""

from __future__ import annotations

from tests.helpers import batch
from victimfusion import WorldModel, load_config, parse_message
from victimfusion.tracking.tracker import FeatureTracker

MERGE = {"max_score": 1.0, "min_duration": 2.0}


def face_tracker(profile: str = "default") -> FeatureTracker:
    cfg = load_config(profile=profile)
    return FeatureTracker("face", cfg.feature_types["face"])


def two_faces(t: FeatureTracker, n: int, dt: float = 0.3):
    """One face seen as two: a noisy feature beats the new-track gate once (0.24 m / 0.14 m
    > 1.5, eq. 4.9), then the features fall alternately nearer one track and the other."""
    out = []
    t.handle(parse_message(batch(0.0, "face", [((2.0, 0.0, 0.4), 0.07)])))
    t.handle(parse_message(batch(0.1, "face", [((2.0, 0.24, 0.4), 0.07)])))
    for i in range(n):
        y = 0.15 if i % 2 else 0.03
        stamp = 0.2 + dt * i
        res = t.handle(parse_message(batch(stamp, "face", [((2.0, y, 0.4), 0.07)])))
        out.append((stamp, res))
    return out


def test_two_tracks_of_one_face_merge_into_the_older_after_agreeing_long_enough():
    t = face_tracker()
    assert t.config.merge is not None
    results = two_faces(t, 20)
    merged = [(s, r.merged) for s, r in results if r.merged]
    assert len(merged) == 1
    stamp, pairs = merged[0]
    assert pairs == ((1, 2),)
    # they agreed for min_duration seconds first (the second track exists from 0.1 s)
    assert stamp >= 0.1 + t.config.merge.min_duration
    assert len(t) == 1 and int(t.table.number[0]) == 1
    # The older track took the younger's features: every feature counts once.
    assert int(t.table.n_features[0]) == 2 + 20
    assert 0.05 < t.table.position[0][1] < 0.13


def test_the_thesis_profile_never_merges():
    t = face_tracker("thesis")
    assert t.config.merge is None
    results = two_faces(t, 12)
    assert not any(r.merged for _, r in results)
    assert len(t) == 2


def test_tracks_apart_or_with_other_texts_never_merge():
    t = face_tracker()
    for i in range(20):
        t.handle(
            parse_message(
                batch(0.3 * i, "face", [((2.0, 0.0, 0.4), 0.07), ((2.0, 0.3, 0.4), 0.07)])
            )
        )
    assert len(t) == 2  # 0.3 m apart: score 0.3 / 0.14 > 1
    cfg = load_config()
    qr = FeatureTracker("qr", cfg.feature_types["qr"])
    for i in range(20):
        qr.handle(
            parse_message(
                batch(0.3 * i, "qr", [((2.0, 0.0, 0.4), 0.06, "A"), ((2.0, 0.02, 0.4), 0.06, "B")])
            )
        )
    assert len(qr) == 2


def test_one_face_makes_one_victim_in_the_default_profile():
    got = {}
    for profile in ("thesis", "default"):
        wm = WorldModel(load_config(profile=profile))
        wm.handle(batch(0.0, "face", [((2.0, 0.0, 0.4), 0.07)]))
        wm.handle(batch(0.05, "face", [((2.0, 0.24, 0.4), 0.07)]))
        for i in range(25):
            s = 0.1 + 0.3 * i
            y = 0.15 if i % 2 else 0.03
            wm.handle(batch(s, "face", [((2.0, y, 0.4), 0.07)]))
            for k in range(3):
                wm.handle(batch(s + 0.1 * k, "heat", [((2.1, 0.1, 0.35), 0.15)]))
        got[profile] = [o.type for o in wm.objects()]
    assert got["thesis"].count("victim") == 2  # two face tracks, one shared heat track
    assert got["default"] == ["victim"]
