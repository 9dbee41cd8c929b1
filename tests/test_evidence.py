"""Contrary evidence in the world model: looks and sightings of every type at a track's place."""

from __future__ import annotations

import pytest

from tests.helpers import batch
from victimfusion import WorldModel, load_config
from victimfusion.errors import VictimFusionError
from victimfusion.evidence import EvidenceCounter
from victimfusion.messages import parse_message

FACE = (2.0, 0.0, 0.4)


def _look(wm, n, heat=None, t0=0.0):
    """n frames: the face detector sees the face, the thermal camera looks 3 times per frame."""
    for i in range(n):
        t = t0 + 0.3 * i
        wm.handle(batch(t, "face", [(FACE, 0.1)]))
        for k in range(3):
            feats = [] if heat is None else [(heat, 0.15)]
            wm.handle(batch(t + 0.1 * k, "heat", feats))


def test_a_face_the_thermal_camera_never_saw_warm_is_no_victim_by_default():
    wm = WorldModel(load_config())
    _look(wm, 30)
    (obj,) = wm.objects()
    assert obj.type == "face"
    ev = wm.object_evidence(list(obj.tracks))
    assert ev["heat"] == (90, 0) and ev["face"] == (30, 30)


def test_a_warm_face_is_a_victim_in_both_profiles():
    for profile in ("thesis", "default"):
        wm = WorldModel(load_config(profile=profile))
        _look(wm, 30, heat=(2.1, 0.0, 0.35))
        (obj,) = wm.objects()
        assert obj.type == "victim", profile


def test_a_false_face_beside_a_cold_hole_is_a_victim_only_in_the_thesis_profile():
    # Hole 1 and the wood-grain face 0.3 m from it (moving-robot): Table 4.1 gives
    # face + hole -> victim; the thermal camera looking at it and never seeing heat
    # (and the pair gate of the fusion) make it no victim in the default profile.
    got = {}
    for profile in ("thesis", "default"):
        wm = WorldModel(load_config(profile=profile))
        for i in range(40):
            t = 0.3 * i
            faces = [(FACE, 0.07)] if i % 3 == 0 else []
            wm.handle(batch(t, "face", faces))
            wm.handle(batch(t, "hole", [((2.0, 0.3, 0.35), 0.12)]))
            wm.handle(batch(t, "heat", []))
        got[profile] = [o.type for o in wm.objects()]
    assert got["thesis"] == ["victim"]
    # default: the pair gate keeps them apart (0.3 m / 0.19 m > 1.5), a face and a hole
    assert sorted(got["default"]) == ["face", "hole"]


def test_a_track_out_of_view_or_behind_a_wall_gets_no_look():
    wm = WorldModel(load_config())
    for i in range(5):
        wm.handle(batch(0.1 * i, "face", [(FACE, 0.1)]))
    counter = EvidenceCounter(1.5)
    away = batch(1.0, "heat", [], orientation=(0.0, 0.0, 1.0, 0.0))  # facing backwards
    counter.observe(parse_message(away), wm.trackers, None)
    assert counter.counts("face/1") == {}
    hidden = parse_message(batch(1.0, "heat", []))
    counter.observe(hidden, wm.trackers, lambda sensor, pts: [False] * len(pts))
    assert counter.counts("face/1") == {}
    counter.observe(hidden, wm.trackers, None)
    warm = parse_message(batch(1.1, "heat", [((2.3, 0.0, 0.4), 0.1)]))
    counter.observe(warm, wm.trackers, None)
    far = parse_message(batch(1.2, "heat", [((2.4, 0.0, 0.4), 0.1)]))  # 0.4 m / 0.2 m > 1.5
    counter.observe(far, wm.trackers, None)
    assert counter.counts("face/1") == {"heat": (3, 1)}


def test_the_thesis_profile_counts_nothing():
    wm = WorldModel(load_config(profile="thesis"))
    with pytest.raises(VictimFusionError, match="only with classify.method: evidence"):
        wm.object_evidence(["face/1"])
