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


def _face_below_a_heat_reflection(profile):
    """A false face 0.25 m below a heat reflection's blob that spills onto it in 1 of 3 looks."""
    wm = WorldModel(load_config(profile=profile))
    for i in range(30):
        t = 0.3 * i
        wm.handle(batch(t, "face", [((2.0, 0.0, 0.2), 0.08)] if i % 3 == 0 else []))
        for k in range(3):
            spill = k == 0
            heat = ((2.0, 0.0, 0.45), 0.2) if spill else ((2.0, 0.0, 0.72), 0.15)
            wm.handle(batch(t + 0.1 * k, "heat", [heat]))
    wm.flush()
    return wm


def test_heat_that_went_to_another_objects_track_is_no_evidence_for_a_face():
    # Regression (moving-robot seed 10): the "heat on wall" blob spilled onto a clutter
    # face 0.39 m below it a third of the time; the fusion kept the two apart, but the
    # face's heat sightings made it a victim. Those sightings belong to the heat track
    # that the fusion put into another object (the reflection's heat source).
    wm = _face_below_a_heat_reflection("default")
    by_type = {o.type: o for o in wm.objects()}
    assert set(by_type) == {"face", "heat_source"}
    assert by_type["face"].tracks == ("face/1",)
    # the 30 looks that saw the reflection's heat are left out; 60 saw no heat there
    assert wm.object_evidence(["face/1"])["heat"] == (60, 0)


def _victim_like(profile, temperature_c=None, size_m=None):
    wm = WorldModel(load_config(profile=profile))
    for i in range(30):
        face = {"position": [2.0, 0.0, 0.55], "radius": 0.07}
        if size_m is not None:
            face["size_m"] = size_m
        heat = {"position": [2.05, 0.0, 0.4], "radius": 0.15}
        if temperature_c is not None:
            heat["temperature_c"] = temperature_c
            heat["temperature_max_c"] = temperature_c + 1.5
        fb = batch(0.3 * i, "face", [])
        fb["features"] = [face]
        hb = batch(0.3 * i + 0.1, "heat", [])
        hb["features"] = [heat]
        wm.handle(fb)
        wm.handle(hb)
    wm.flush()
    (obj,) = wm.objects()
    return obj


@pytest.mark.parametrize(
    ("temperature_c", "size_m", "is_victim"),
    [
        (None, None, True),  # not measured: says nothing
        (34.0, 0.18, True),  # a body and a face
        (60.0, 0.18, False),  # a radiator is not a person (a face and a heat source)
        (34.0, 0.45, False),  # a poster's face, larger than life, over warm pipes
    ],
)
def test_physical_attributes_count_in_the_default_profile_only(temperature_c, size_m, is_victim):
    obj = _victim_like("default", temperature_c, size_m)
    assert (obj.type == "victim") == is_victim, obj.scores
    if not is_victim:
        assert obj.scores["victim"] < 0.01
    assert _victim_like("thesis", temperature_c, size_m).type == "victim"  # Table 4.1
