"""Incremental fusion: only changed components are searched again, and the result
always equals a full fusion (property-tested over sequences of cycles)."""

from __future__ import annotations

import re
from dataclasses import replace

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.helpers import batch
from victimfusion import WorldModel
from victimfusion.fusion.hypothesis import FusionRules, FusionTrack
from victimfusion.fusion.search import FusionCache, fuse


class IncrementalFusion:
    """``fuse`` with a :class:`FusionCache`, counting searched and reused components."""

    def __init__(self, rules: FusionRules) -> None:
        self.rules, self.cache = rules, FusionCache()
        self.searched = self.reused = 0

    def fuse(self, tracks):
        hits, misses = self.cache.hits, self.cache.misses
        chosen = fuse(self.rules, tracks, self.cache)
        self.searched, self.reused = self.cache.misses - misses, self.cache.hits - hits
        return chosen


def renumbered(tracks: list[FusionTrack]) -> list[FusionTrack]:
    """Keys in type order, then age (as WorldModel.fusion_tracks gives them)."""
    ordered = sorted(tracks, key=lambda t: (t.type_index, t.key))
    return [replace(t, key=i) for i, t in enumerate(ordered)]


@st.composite
def cycles(draw):
    n_types = draw(st.integers(1, 3))
    slots = tuple(draw(st.integers(1, 2)) for _ in range(n_types))
    shared = tuple(draw(st.booleans()) for _ in range(n_types))
    rules = FusionRules(
        type_names=tuple(f"t{k}" for k in range(n_types)),
        slots=slots,
        shared=shared,
        exclusive=tuple(draw(st.booleans()) for _ in range(n_types)),
        verification=(False,) * n_types,
        penalty_no_feature=draw(st.sampled_from([0.1, 0.3, 0.5, 1.0])),
        penalty_new_object=draw(st.sampled_from([0.0, 1.0, 7.0])),
    )
    place = st.tuples(
        st.integers(-20, 20).map(lambda i: i * 0.25),
        st.integers(-20, 20).map(lambda i: i * 0.25),
        st.just(0.3),
    )
    serial = iter(range(10_000))

    def new_track() -> FusionTrack:
        n = next(serial)
        k = draw(st.integers(0, n_types - 1))
        r = draw(st.sampled_from([0.05, 0.1, 0.3]))
        return FusionTrack(
            key=10_000 + n,  # age order
            id=f"t{k}/{n}",
            type_index=k,
            position=draw(place),
            radius=r,
            probability=draw(st.sampled_from([0.6, 0.9])),
            weight=1.0 / r,
        )

    tracks = [new_track() for _ in range(draw(st.integers(1, 12)))]
    steps = [renumbered(tracks)]
    for _ in range(draw(st.integers(1, 5))):
        edited = []
        for t in tracks:
            action = draw(st.sampled_from(["keep", "keep", "keep", "move", "prob", "drop"]))
            if action == "move":
                t = replace(t, position=draw(place))
            elif action == "prob":
                t = replace(t, probability=draw(st.sampled_from([0.5, 0.7, 0.95])))
            if action != "drop":
                edited.append(t)
        edited += [new_track() for _ in range(draw(st.integers(0, 3)))]
        tracks = edited or [new_track()]
        steps.append(renumbered(tracks))
    return rules, steps


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cycles())
def test_incremental_fusion_equals_a_full_fusion_in_every_cycle(case):
    rules, steps = case
    incremental = IncrementalFusion(rules)
    for tracks in steps:
        got = incremental.fuse(tracks)
        want = fuse(rules, tracks)
        assert [h.key for h in got] == [h.key for h in want]
        assert [h.score for h in got] == [h.score for h in want]
        assert [[t.id for t in h.tracks] for h in got] == [[t.id for t in h.tracks] for h in want]
        assert [h.position for h in got] == [h.position for h in want]


def test_unchanged_components_are_not_searched_again():
    rules = FusionRules(
        type_names=("a", "b"),
        slots=(1, 1),
        shared=(False, False),
        exclusive=(False, False),
        verification=(False, False),
        penalty_no_feature=0.5,
        penalty_new_object=1.0,
    )

    def track(key, k, x, p=0.9):
        return FusionTrack(key, f"{'ab'[k]}/{key}", k, (x, 0.0, 0.0), 0.1, p, 10.0)

    far_apart = [track(0, 0, 0.0), track(1, 0, 10.0), track(2, 1, 0.1), track(3, 1, 20.0)]
    fusion = IncrementalFusion(rules)
    fusion.fuse(far_apart)
    assert (fusion.searched, fusion.reused) == (3, 0)
    fusion.fuse(far_apart)
    assert (fusion.searched, fusion.reused) == (0, 3)
    moved = [*far_apart[:3], track(3, 1, 20.5)]
    assert [h.key for h in fusion.fuse(moved)] == [h.key for h in fuse(rules, moved)]
    assert (fusion.searched, fusion.reused) == (1, 2)


def test_the_world_models_objects_equal_a_fresh_full_fusion():
    wm = WorldModel()
    for i in range(40):
        x = 1.0 + (i % 8) * 6.0  # further apart than the components' reach (4.5 m)
        wm.handle(batch(0.25 * i, "face", [((x, 0.0, 0.4), 0.1)], fov=None))
        wm.handle(batch(0.25 * i, "heat", [((x + 0.05, 0.0, 0.4), 0.2)], fov=None))
    wm.flush()
    # a batch that changes no track: the next cycle reuses every component
    hits, misses = wm._fusion_cache.hits, wm._fusion_cache.misses
    assert wm.handle(batch(20.0, "hole", [], fov=None)).fused
    assert wm._fusion_cache.misses == misses and wm._fusion_cache.hits == hits + 8
    full = fuse(wm._rules, wm.fusion_tracks())
    assert sorted(o.tracks for o in wm.objects()) == sorted(
        tuple(t.id for t in h.tracks) for h in full
    )


def test_reused_components_and_objects_give_the_objects_of_a_full_fusion_every_cycle():
    import numpy as np

    class FullWorld(WorldModel):
        """Searches every component and makes every object again in every cycle."""

        def _fuse(self):
            self._fusion_cache, self._object_cache = FusionCache(), {}
            return super()._fuse()

    fast, full = WorldModel(), FullWorld()
    rng = np.random.default_rng(3)
    for i in range(160):
        x = float(rng.integers(0, 6)) * 5.0
        kind = ["face", "heat", "hole", "motion"][i % 4]
        feats = [((x + rng.normal(0, 0.02), 1.0, 0.4), 0.1)] if rng.random() < 0.8 else []
        msg = batch(0.2 * i, kind, feats, sensor_position=(x - 1.0, 1.0, 0.4))
        a, b = fast.handle(msg), full.handle(msg)
        assert a.objects == b.objects
    assert fast.flush().objects == full.flush().objects
    assert fast.objects_document() == full.objects_document()


class _FullFusionWorld(WorldModel):
    """Searches every cluster and makes every object again in every cycle, with the
    tracks numbered 0, 1, 2, ... (the keys of the literal algorithm)."""

    def fusion_tracks(self):
        return [replace(t, key=i) for i, t in enumerate(super().fusion_tracks())]

    def _fuse(self):
        self._fusion_cache, self._object_cache = FusionCache(), {}
        return super()._fuse()


@st.composite
def _streams(draw):
    """A robot that drives along 8 places (tracks come, are confirmed, decay, merge and
    are deleted), with empty batches, batches without a field of view and verifications."""
    kinds = ["face", "heat", "hole", "motion", "qr"]
    steps = []
    for i in range(draw(st.integers(5, 60))):
        stamp = 0.3 * i
        action = draw(st.sampled_from(["see"] * 6 + ["empty", "verify", "everywhere"]))
        x = draw(st.integers(0, 7)) * 2.5
        if action == "verify":
            steps.append({"stamp": stamp, "verification": {
                "action": "add", "type": draw(st.sampled_from(["verified_victim", "false_victim"])),
                "position": [x, 1.0, 0.4], "radius": 0.3}})
            continue
        kind = draw(st.sampled_from(kinds))
        n = 0 if action == "empty" else draw(st.integers(1, 3))
        feats = []
        for _ in range(n):
            dx = draw(st.sampled_from([0.0, 0.05, 0.15, 0.4]))
            place = (x + dx, 1.0, 0.4)
            feats.append((place, 0.1, f"sheet {x:g}") if kind == "qr" else (place, 0.1))
        fov = None if action == "everywhere" else {
            "kind": "frustum", "h_fov_deg": 58.0, "v_fov_deg": 45.0,
            "min_range": 0.4, "max_range": 4.0}
        steps.append(batch(stamp, kind, feats, sensor_position=(x - 1.5, 1.0, 0.4), fov=fov))
    return steps


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_streams(), st.sampled_from(["default", "thesis"]))
def test_the_incremental_world_model_equals_a_full_fusion_after_every_message(stream, profile):
    from victimfusion.config import load_config
    from victimfusion.errors import MessageError

    config = load_config(profile=profile)
    fast, full = WorldModel(config), _FullFusionWorld(config)
    for msg in stream:
        try:
            a = fast.handle(msg)
        except MessageError as exc:  # e.g. a type the profile lacks: both refuse it
            import pytest

            with pytest.raises(MessageError, match=re.escape(str(exc))):
                full.handle(msg)
            continue
        b = full.handle(msg)
        assert a.objects == b.objects
        assert fast.objects() == full.objects()
    assert fast.flush().objects == full.flush().objects
    assert fast.objects_document() == full.objects_document()
    assert fast.tracks_document() == full.tracks_document()
    assert fast.objects() or not fast.tracks()  # objects are made whenever tracks count


def test_a_cluster_with_the_same_tracks_and_keys_is_reused_as_it_is():
    wm = WorldModel()
    for i in range(30):
        x = 1.0 + (i % 6) * 6.0
        wm.handle(batch(0.25 * i, "face", [((x, 0.0, 0.4), 0.1)], fov=None))
    wm.flush()
    tracks = wm.fusion_tracks()
    assert [t.key for t in tracks] == sorted(t.key for t in tracks)  # the order of age
    cache = FusionCache()
    first = fuse(wm._rules, tracks, cache)
    again = fuse(wm._rules, wm.fusion_tracks(), cache)
    assert cache.hits == len(first) and all(a is b for a, b in zip(first, again, strict=True))
    before = {o.id: o for o in wm.objects()}
    assert wm.handle(batch(20.0, "hole", [], fov=None)).fused  # nothing changed
    assert all(o is before[o.id] for o in wm.objects())  # the same objects, not copies


def test_a_reused_object_follows_its_sightings_when_their_owner_becomes_counted():
    # A face (0 m) gets one heat sighting from a feature 0.25 m away that starts a
    # tentative heat track H. H is then seen only by a narrow view that does not reach
    # the face, drifts to 0.45 m (beyond the pair gate: its own object) and is confirmed:
    # the face's sighting now belongs to H's object, though nothing touched the face.
    from victimfusion import load_config

    config = load_config(profile="default")
    fast, full = WorldModel(config), _FullFusionWorld(config)
    wide = {"kind": "sphere", "radius": 5.0}
    narrow = {"kind": "sphere", "radius": 0.3}
    face = [((0.0, 0.0, 0.4), 0.1)]
    msgs = [batch(0.1 * i, "face", face, fov=wide) for i in range(3)]
    msgs.append(batch(0.4, "heat", [((0.25, 0.0, 0.4), 0.1)], fov=wide))
    for i, x in enumerate((0.5, 0.6)):
        msgs.append(batch(0.5 + 0.1 * i, "heat", [((x, 0.0, 0.4), 0.1)],
                          sensor_position=(0.6, 0.0, 0.4), fov=narrow))
    for msg in msgs:
        fast.handle(msg)
        full.handle(msg)
        assert fast.flush().objects == full.flush().objects
    assert len(fast.objects()) == 2  # the face and H apart
