"""Looked and seen: how often each feature type's sensors could see a track's place, and did.

A track of one type knows how often its own sensor saw it (``n_features``)
and should have (``n_visible``, 4.3.2). For classification with contrary
evidence (:func:`victimfusion.classify.classify_evidence`) an object also
needs the same counts for the types it has *no* track of: "the thermal camera
looked at this face 200 times and never saw heat". :class:`EvidenceCounter`
keeps them: for every batch of feature type X it takes the places of the
tracks of the other types, tests them against the batch's field of view and
occlusion exactly as the trackers do (4.3), and counts for each visible track
one *look* of X and, when a feature of the batch lies at its place (the eq.
4.9 score ``d / (radius_track + radius_feature)`` below ``score``, the
trackers' "same place"), one *sighting* of X.

Each sighting remembers the X track its feature went to (its *owner*). When
the fusion puts that X track into another object, the sighting is that
object's evidence, not this one's (:func:`object_evidence`, ``elsewhere``):
a heat reflection on a wall whose blob spills onto a false face 0.4 m away a
third of the time is the reflection's heat, and the face, which the fusion
kept apart from it, is not called a victim on it. Those looks are left out
(the neighbour hid whatever was there); the other looks still count.

The counter is state of the world model, changed only in ``handle`` (it
runs right after the batch's tracker).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from .errors import VictimFusionError
from .geometry.fov import points_in_view
from .ids import TrackId, id_type
from .messages import FeatureBatch
from .tracking.tracker import FeatureTracker, OcclusionTest

#: (looks, sightings) of one feature type at one place.
Counts = tuple[int, int]


class EvidenceCounter:
    """Looks and sightings of every feature type at the place of every track.

    Args:
        score: the eq. 4.9 score below which a feature counts as seen at a track's place.
    """

    def __init__(self, score: float) -> None:
        self.score = float(score)
        # track id -> feature type -> [looks, sightings]
        self._counts: dict[str, dict[str, list[int]]] = {}
        # track id -> owner track id -> sightings whose feature went to that owner
        self._owned: dict[str, dict[str, int]] = {}
        self._alias: dict[str, str] = {}  # absorbed track id -> the track it merged into
        self._batches = 0
        self._view_key: tuple | None = None
        # the view's answers so far: (track keys sorted, their places, visible)
        self._view_cache: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def counts(self, track_id: str) -> dict[str, Counts]:
        """The (looks, sightings) per other feature type at this track's place."""
        return {k: (v[0], v[1]) for k, v in self._counts.get(track_id, {}).items()}

    def owned(self, track_id: str) -> dict[str, int]:
        """Sightings at this track's place per owner track (the track their feature went to)."""
        out: dict[str, int] = {}
        for owner, n in self._owned.get(track_id, {}).items():
            owner = self._resolve(owner)
            out[owner] = out.get(owner, 0) + n
        return out

    def _resolve(self, track_id: str) -> str:
        seen = set()
        while track_id in self._alias and track_id not in seen:
            seen.add(track_id)
            track_id = self._alias[track_id]
        return track_id

    def observe(
        self,
        batch: FeatureBatch,
        trackers: Mapping[str, FeatureTracker],
        occlusion: OcclusionTest | None,
        owners: Sequence[str | None] | None = None,
    ) -> None:
        """Count one look (and maybe a sighting) of ``batch.feature_type`` per visible track.

        Args:
            batch: the batch, after its tracker handled it.
            trackers: every feature type's tracker.
            occlusion: the world model's occlusion test (None: none).
            owners: optional, per feature of the batch, the id of the track it
                was assigned to or started (None: no track).
        """
        if batch.sensor.fov is None:
            return
        others: list[FeatureTracker] = []
        places: list[np.ndarray] = []
        radii: list[np.ndarray] = []
        keys: list[np.ndarray] = []
        for k, (name, tracker) in enumerate(trackers.items()):
            if name == batch.feature_type or tracker.config.verification or not len(tracker):
                continue
            t = tracker.table
            others.append(tracker)
            places.append(t.position)
            radii.append(t.radius)
            keys.append((np.int64(k) << np.int64(40)) | t.number.astype(np.int64))
        if not others:
            return
        points = np.concatenate(places)
        radius = np.concatenate(radii)
        key = np.concatenate(keys)  # type index << 40 | track number: one int per track
        inside = self._visible(batch, key, points, occlusion)
        if inside is None:
            return  # the map cannot answer: this batch counts as no look at all
        if len(inside):
            if batch.features:
                feats = np.array([f.position for f in batch.features], dtype=float)
                f_radius = np.array([f.radius for f in batch.features], dtype=float)
                d = np.linalg.norm(points[inside][:, None, :] - feats[None, :, :], axis=2)
                score = d / (radius[inside][:, None] + f_radius[None, :])  # eq. 4.9
                near = score < self.score
                # the feature nearest in score is the one seen at the place
                nearest = np.where(near.any(axis=1), score.argmin(axis=1), -1)
            else:
                nearest = np.full(len(inside), -1)
            ftype = batch.feature_type
            names = list(trackers)
            mask = np.int64((1 << 40) - 1)
            for k, f in zip(key[inside].tolist(), nearest.tolist(), strict=True):
                track_id = f"{names[k >> 40]}/{k & mask}"  # FeatureTracker.track_id
                c = self._counts.setdefault(track_id, {}).setdefault(ftype, [0, 0])
                c[0] += 1
                if f >= 0:
                    c[1] += 1
                    owner = owners[f] if owners is not None else None
                    if owner is not None:
                        mine = self._owned.setdefault(track_id, {})
                        mine[owner] = mine.get(owner, 0) + 1
        self._batches += 1
        if self._batches % 256 == 0:
            self._prune(trackers)

    def _visible(
        self,
        batch: FeatureBatch,
        key: np.ndarray,
        points: np.ndarray,
        occlusion: OcclusionTest | None,
    ) -> np.ndarray | None:
        """Indices of ``points`` the batch's sensor could see (field of view, then occlusion).

        The detectors of one sensor send one batch each from the same view
        (one tick), so the answers are kept for the view (by track ``key``
        and place) and reused for the tracks that have not moved since.
        """
        sensor = batch.sensor
        view = (
            batch.stamp,
            sensor.frame,
            sensor.position,
            sensor.orientation,
            sensor.fov,
            id(occlusion),
        )
        if view != self._view_key:
            self._view_key, self._view_cache = view, None
        visible = np.zeros(len(key), dtype=bool)
        todo = np.ones(len(key), dtype=bool)
        if self._view_cache is not None:
            c_key, c_points, c_visible = self._view_cache
            at = np.minimum(np.searchsorted(c_key, key), len(c_key) - 1)
            known = (c_key[at] == key) & (c_points[at] == points).all(axis=1)
            visible[known] = c_visible[at[known]]
            todo = ~known
        if todo.any():
            sub = points[todo]
            answer = points_in_view(sensor, sub)
            idx = np.flatnonzero(answer)
            if occlusion is not None and len(idx):
                try:
                    answer[idx] = np.asarray(occlusion(sensor, sub[idx]), dtype=bool)
                except VictimFusionError:
                    return None
            visible[todo] = answer
            if self._view_cache is None:
                all_key, all_points, all_visible = key[todo], sub, answer
            else:
                c_key, c_points, c_visible = self._view_cache
                all_key = np.concatenate([c_key, key[todo]])
                all_points = np.concatenate([c_points, sub])
                all_visible = np.concatenate([c_visible, answer])
            order = np.argsort(all_key, kind="stable")
            self._view_cache = (all_key[order], all_points[order], all_visible[order])
        return np.flatnonzero(visible).astype(np.int64)

    def _prune(self, trackers: Mapping[str, FeatureTracker]) -> None:
        """Forget the counts of deleted tracks."""
        live = {
            tracker.track_id(int(n)) for tracker in trackers.values() for n in tracker.table.number
        }
        for key in [k for k in self._counts if k not in live]:
            del self._counts[key]
            self._owned.pop(key, None)
        self._alias = {k: v for k, v in self._alias.items() if self._resolve(v) in live}

    def merge(self, kept: str, absorbed: str) -> None:
        """Add the counts of an absorbed track to the track it was merged into."""
        self._alias[absorbed] = kept
        owned = self._owned.pop(absorbed, {})
        if owned:
            mine_owned = self._owned.setdefault(kept, {})
            for owner, n in owned.items():
                mine_owned[owner] = max(mine_owned.get(owner, 0), n)
        gone = self._counts.pop(absorbed, None)
        if not gone:
            return
        mine = self._counts.setdefault(kept, {})
        for ftype, (looks, seen) in gone.items():
            c = mine.setdefault(ftype, [0, 0])
            c[0] = max(c[0], looks)  # the same looks, seen from two nearby places
            c[1] = max(c[1], seen)


def object_evidence(
    track_ids: Sequence[str],
    trackers: Mapping[str, FeatureTracker],
    counter: EvidenceCounter,
    rows: Mapping[str, Mapping[int, int]] | None = None,
    elsewhere: frozenset[str] | set[str] = frozenset(),
) -> dict[str, Counts]:
    """(looks, sightings) per feature type for one object made of ``track_ids``.

    A type the object has a track of takes that track's own counts
    (``n_visible``, ``n_features``; its most looked-at track). A type it has
    no track of takes the counts at the place of the object's track that the
    type's sensors looked at most, less the looks whose sighting belongs to a
    track in ``elsewhere`` (the tracks the fusion put into other objects).

    Args:
        rows: Optional: feature type -> track number -> table row
            (:func:`track_rows`), so that a fusion cycle's many objects
            find their tracks without a search of the table each.
        elsewhere: the ids of the tracks in other objects.
    """
    own: dict[str, Counts] = {}
    for tid in track_ids:
        parsed = TrackId.try_parse(tid)  # another robot's id (a team) is no track here
        if parsed is None:
            continue
        ftype, number = parsed
        tracker = trackers.get(ftype)
        if tracker is None or tracker.config.verification:
            continue
        if rows is not None:
            row = rows[ftype].get(number)
            if row is None:
                continue
            r = row
        else:
            found = np.flatnonzero(tracker.table.number == number)
            if not len(found):
                continue
            r = int(found[0])
        c = (int(tracker.table.n_visible[r]), int(tracker.table.n_features[r]))
        if ftype not in own or c[0] > own[ftype][0]:
            own[ftype] = c
    out = dict(own)
    for tid in track_ids:
        owned = counter.owned(tid) if elsewhere else {}
        for ftype, c in counter.counts(tid).items():
            if ftype in own:
                continue
            other = sum(
                n for owner, n in owned.items()
                if owner in elsewhere and id_type(owner) == ftype
            )
            if other:
                c = (c[0] - other, c[1] - other)
            if ftype not in out or c[0] > out[ftype][0]:
                out[ftype] = c
    return out


def track_rows(trackers: Mapping[str, FeatureTracker]) -> dict[str, dict[int, int]]:
    """Feature type -> track number -> row of its table (for :func:`object_evidence`)."""
    return {
        name: dict(zip(t.table.number.tolist(), range(len(t.table)), strict=True))
        for name, t in trackers.items()
    }
