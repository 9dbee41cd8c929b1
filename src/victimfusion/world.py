"""WorldModel: the façade over tracking, fusion, classification and verification.

    wm = WorldModel(load_config())
    update = wm.handle({"stamp": 1.0, "detector": "kinect_face", "feature_type": "face", ...})
    update.objects  # the new objects when this message ran a fusion cycle, else None
    wm.flush()      # at the end of a stream: fuse what changed since the last cycle
    wm.tracks()     # the feature tracks that count (4.3)
    wm.objects()    # fused (4.4) and classified (4.5) objects, verification included (4.6)

State changes only in :meth:`WorldModel.handle` and :meth:`WorldModel.flush`;
reading (``tracks()``, ``objects()``) never fuses, so a console that polls
cannot change ids or results. Fusion runs inside ``handle()`` when the
stream's stamp passes ``fusion.interval`` and after every verification.

The world model has no clock and no I/O: time is the stamp inside messages,
so a replay gives the same result every time. A message that is malformed or
does not fit the config raises :class:`MessageError` and changes nothing.
The occlusion map is loaded by the caller (:func:`load_occlusion`, or
:meth:`WorldModel.from_config`).
"""

from __future__ import annotations

from collections import OrderedDict, defaultdict
from collections.abc import Iterator, Mapping, Set
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .attributes import AttributeStats, attributes_signature, object_attributes
from .classify import classifier
from .config import Config, MapConfig, load_config
from .errors import ConfigError, MessageError, VictimFusionError
from .evidence import EvidenceCounter, object_evidence, track_rows
from .fusion.hypothesis import FusionRules, FusionTrack, Hypothesis, type_allowed
from .fusion.objects import (
    OBJECT_POSITION,
    OBJECT_PROBABILITY,
)
from .fusion.search import FusionCache, fuse, signature
from .geometry.fov import points_in_view
from .ids import ObjectId, TrackId, id_type
from .messages import (
    FeatureBatch,
    Message,
    ObjectSnapshot,
    TrackSnapshot,
    Verification,
    parse_message,
)
from .tracking.tracker import BatchResult, FeatureTracker, OcclusionTest

if TYPE_CHECKING:
    from .geometry.visibility import OcclusionTest as MapOcclusionTest

#: A verification naming an object and a position: the position may lie this far outside
#: the object's radius (metres); farther, the two name different places and it is refused.
OBJECT_POSITION_TOLERANCE_M = 0.5


@dataclass(frozen=True)
class Update:
    """What one :meth:`WorldModel.handle` (or :meth:`WorldModel.flush`) call changed.

    Sinks take these instead of polling the world model.

    Attributes:
        stamp: The stream's stamp after the call (the latest stamp seen).
        kind: ``batch``, ``duplicate`` (a re-sent batch, not counted again),
            ``verification_add``, ``verification_delete`` or ``flush``.
        batch: What a FeatureBatch did to its tracker (assigned, created, unseen,
            deleted track numbers and warnings); None otherwise.
        track_id: The verification track added or deleted (``verified_victim/1``);
            for an add that the object already had, its existing track.
        replaced: The verification tracks an add replaced (``false_victim`` on an
            object that held ``verified_victim/1`` replaces that one).
        unchanged: True when the call changed nothing (a re-sent batch, a
            verification the object already had).
        objects: The new objects when this call ran a fusion cycle, else None.
    """

    stamp: float | None
    kind: str
    batch: BatchResult | None = None
    track_id: str | None = None
    objects: tuple[ObjectSnapshot, ...] | None = None
    replaced: tuple[str, ...] = ()
    unchanged: bool = False

    @property
    def fused(self) -> bool:
        """Whether this call ran a fusion cycle (``objects`` holds its result)."""
        return self.objects is not None


class WorldModel:
    """Feature trackers per type, object fusion, classification and verification.

    Args:
        config: the configuration; None loads the built-in default.
        occlusion: an optional occlusion test ``(sensor, points) -> visible mask``
            used by every tracker, so a track hidden behind a wall is not
            counted as unseen (see :mod:`victimfusion.geometry`). A config
            that names a map (``map.file``) needs it: pass
            ``load_occlusion(config.map)`` or use :meth:`from_config`.

    Raises:
        ConfigError: the config names a map but no occlusion test is given.
    """

    def __init__(self, config: Config | None = None, occlusion: OcclusionTest | None = None):
        self.config = config if config is not None else load_config()
        if occlusion is None and self.config.map.file is not None:
            raise ConfigError(
                f"{self.config.source}: map.file = {self.config.map.file!r}: the world model "
                "does not load files; pass occlusion=load_occlusion(config.map) or use "
                "WorldModel.from_config(config)"
            )
        self.occlusion = occlusion
        self.trackers: dict[str, FeatureTracker] = {
            name: FeatureTracker(name, cfg) for name, cfg in self.config.feature_types.items()
        }
        self._rules = FusionRules.from_config(self.config)
        self._fusion_cache = FusionCache()  # clusters unchanged since the last cycle
        self._object_cache: dict = {}  # the objects (4.4.1, 4.4.2, 4.5) of those hypotheses
        # the dirty set: each hypothesis of the last cycle with its object, and what changed
        # since (tracks touched by batches, owners merged, counted track ids)
        self._made: dict[int, tuple[Hypothesis, Any, ObjectSnapshot]] = {}
        self._made_for: dict | None = None  # the object cache those objects went into
        self._touched: set[str] = set()
        self._counted: set[str] = set()
        self._owners_moved: set[str] = set()
        self._objects: list[ObjectSnapshot] = []
        self._next_object = 1
        self._dirty = False
        self._last_fusion_stamp: float | None = None
        self._interval = self.config.fusion.interval_seconds
        self.stamp: float | None = None
        self.n_handled = 0
        self.n_fusions = 0
        self._evidence = evidence_counter(self.config)
        # physical attributes per track (temperature, size), with the evidence method
        self._attributes = AttributeStats() if self._evidence is not None else None
        # (detector, stamp) -> batches accepted with that key, to recognise a re-sent one
        self._recent: OrderedDict[tuple[str, float], list[FeatureBatch]] = OrderedDict()

    @classmethod
    def from_config(cls, config: Config | None = None) -> WorldModel:
        """A world model with the occlusion test of the config's map (if it names one).

        Raises:
            GeometryError: the map cannot be loaded.
        """
        config = config if config is not None else load_config()
        return cls(config, occlusion=load_occlusion(config.map))

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, Any]:
        """The state as plain, versioned data (:mod:`victimfusion.world_state`): what a
        snapshot stores; :meth:`from_state` takes it back."""
        from .world_state import world_state

        return world_state(self)

    @classmethod
    def from_state(
        cls, state: Mapping[str, Any], config: Config | None = None,
        occlusion: OcclusionTest | None = None,
    ) -> WorldModel:
        """A world model of ``config`` (and ``occlusion``) with the state of :meth:`state`.

        Raises:
            WorldStateError: another schema or version, another config's feature
                types, a damaged field.
        """
        world = cls(config, occlusion=occlusion)
        world.restore(state)
        return world

    def restore(self, state: Mapping[str, Any]) -> None:
        """Take the state of :meth:`state` (of a world model of the same config); on an
        error nothing changes.

        Raises:
            WorldStateError: see :meth:`from_state`.
        """
        from .world_state import load_world_state

        load_world_state(self, state)

    # ------------------------------------------------------------------ input
    def handle(self, message: Message | Mapping[str, Any]) -> Update:
        """Handle one FeatureBatch or Verification (a parsed dict or a message object).

        Fuses when the stream's stamp has passed ``fusion.interval`` since the
        last cycle, and after every accepted verification (the operator sees
        the result at once).

        Returns:
            What changed (:class:`Update`).

        Raises:
            MessageError: the message is malformed or names a type the config
                does not know; the world model is unchanged.
        """
        msg = parse_message(message)
        self._check_stream(msg)
        replaced: tuple[str, ...] = ()
        if isinstance(msg, FeatureBatch):
            if self._is_resent(msg):
                return Update(
                    self.stamp,
                    "duplicate",
                    batch=BatchResult(
                        {}, (), (), (), ("a re-sent batch (same detector, stamp and content); "
                                         "not counted again",)
                    ),
                    unchanged=True,
                )
            unique = _without_duplicate_features(msg)
            kind, batch, track_id = "batch", self._handle_batch(unique), None
            if len(unique.features) < len(msg.features):
                n = len(msg.features) - len(unique.features)
                batch = replace(
                    batch,
                    warnings=(
                        *batch.warnings,
                        f"{n} identical feature(s) in the batch counted once",
                    ),
                )
            self._remember(msg)
        else:
            kind, track_id, replaced, changed = self._handle_verification(msg)
            batch = None
            if not changed:
                return Update(self.stamp, kind, track_id=track_id, unchanged=True)
        self.n_handled += 1
        self._dirty = True
        self.stamp = msg.stamp if self.stamp is None else max(self.stamp, msg.stamp)
        due = kind != "batch" or (
            self._interval is not None
            and (
                self._last_fusion_stamp is None
                or self.stamp - self._last_fusion_stamp >= self._interval
            )
        )
        objects = self._fuse() if due else None
        return Update(
            self.stamp, kind, batch=batch, track_id=track_id, objects=objects, replaced=replaced
        )

    def _check_stream(self, msg: Message) -> None:
        """What needs the config or the stream: the probability band, the stamp's jump."""
        limits = self.config.messages
        if isinstance(msg, FeatureBatch):
            lo, hi = limits.probability_band
            for name in ("p_seen", "p_unseen"):
                p = getattr(msg, name)
                if not lo <= p <= hi:
                    raise MessageError(
                        f"{name} = {p}: outside the accepted band [{lo}, {hi}] "
                        "(messages.probability_band of the config)"
                    )
        jump = limits.max_stamp_jump
        if jump is not None and self.stamp is not None and abs(msg.stamp - self.stamp) > jump:
            raise MessageError(
                f"stamp = {msg.stamp}: {abs(msg.stamp - self.stamp):.6g} s from the stream's "
                f"time {self.stamp}; at most {jump:g} s are accepted "
                "(messages.max_stamp_jump of the config; stamps are seconds)"
            )

    _RECENT_KEYS = 1024

    def _is_resent(self, batch: FeatureBatch) -> bool:
        return batch in self._recent.get((batch.detector, batch.stamp), ())

    _RECENT_PER_KEY = 16  # batches kept per (detector, stamp): a stream of equal stamps stays cheap

    def _remember(self, batch: FeatureBatch) -> None:
        key = (batch.detector, batch.stamp)
        same = self._recent.setdefault(key, [])
        same.append(batch)
        if len(same) > self._RECENT_PER_KEY:
            del same[0]
        self._recent.move_to_end(key)
        while len(self._recent) > self._RECENT_KEYS:
            self._recent.popitem(last=False)

    def flush(self) -> Update:
        """Fuse what changed since the last cycle (call it at the end of a stream).

        Returns:
            An :class:`Update` of kind ``flush``; its ``objects`` are None when
            nothing had changed.
        """
        objects = self._fuse() if self._dirty else None
        return Update(self.stamp, "flush", objects=objects)

    def _tracker(self, feature_type: str, field: str) -> FeatureTracker:
        tracker = self.trackers.get(feature_type)
        if tracker is None:
            raise MessageError(
                f"{field} = {feature_type!r}: unknown feature type; "
                f"the config knows {', '.join(self.trackers)}"
            )
        return tracker

    def _handle_batch(self, batch: FeatureBatch) -> BatchResult:
        tracker = self._tracker(batch.feature_type, "feature_type")
        if tracker.config.verification:
            raise MessageError(
                f"feature_type = {batch.feature_type!r}: a verification type; only the "
                "operator adds those, with a Verification message (action add)"
            )
        if tracker.config.text_match:
            for i, f in enumerate(batch.features):
                if f.text is None:
                    raise MessageError(
                        f"features.{i}.text = null: feature type {batch.feature_type!r} "
                        "matches tracks by text, so every feature needs its decoded text"
                    )
        result = tracker.handle(batch, self.occlusion)
        self._count_evidence(batch, tracker, result)
        return result

    def _count_evidence(
        self, batch: FeatureBatch, tracker: FeatureTracker, result: BatchResult
    ) -> None:
        """Looks and sightings for classification with contrary evidence (evidence.py)."""
        if self._evidence is None:
            return
        for kept, absorbed in result.merged:
            self._evidence.merge(tracker.track_id(kept), tracker.track_id(absorbed))
        owners: list[str | None] = [None] * len(batch.features)
        for f, number in result.assigned.items():
            owners[f] = tracker.track_id(number)
        unassigned = [f for f in range(len(batch.features)) if f not in result.assigned]
        if len(unassigned) == len(result.created):  # each of them started a track
            for f, number in zip(unassigned, result.created, strict=True):
                owners[f] = tracker.track_id(number)
        self._evidence.observe(batch, self.trackers, self.occlusion, owners)
        self._touch(batch, tracker, result)
        stats = self._attributes
        if stats is not None:
            for kept, absorbed in result.merged:
                stats.merge(tracker.track_id(kept), tracker.track_id(absorbed))
            stats.observe(batch, owners)
            if result.deleted or result.merged:
                trackers = self.trackers.values()
                live = (tr.track_id(int(n)) for tr in trackers for n in tr.table.number)
                stats.prune(live)

    def _handle_verification(self, msg: Verification) -> tuple[str, str, tuple[str, ...], bool]:
        """Add or delete a verification track (4.6).

        An add is idempotent and consistent: an object (or place) that already
        holds a verification of that type keeps it (its id is returned, nothing
        changes); one that holds another verification type has it replaced, so
        an object never holds both.

        Returns:
            (kind, track id, replaced track ids, whether anything changed).
        """
        v = msg.verification
        if v.action == "add":
            assert v.type is not None
            tracker = self._tracker(v.type, "verification.type")
            if not tracker.config.verification:
                raise MessageError(
                    f"verification.type = {v.type!r}: not a verification type; "
                    f"verification types: {', '.join(self._verification_types())}"
                )
            position, radius = v.position, v.radius
            held: list[str] = []  # verification tracks the object or place holds now
            if v.object is not None:
                found = {o.id: o for o in self._objects}  # what the operator was shown
                obj = found.get(v.object)
                if obj is None:
                    raise MessageError(
                        f"verification.object = {v.object!r}: no such object; "
                        f"objects now: {', '.join(found) or '(none)'}"
                    )
                self._check_attaches(obj, v.type)
                if position is not None:  # the object's own place, or it names another
                    off = float(np.linalg.norm(np.asarray(position) - np.asarray(obj.position)))
                    if off > obj.radius + OBJECT_POSITION_TOLERANCE_M:
                        raise MessageError(
                            f"verification.position is {off:.2f} m from {obj.id} (radius "
                            f"{obj.radius:.2f} m): give the object or a position, not both "
                            "for different places"
                        )
                position = position if position is not None else obj.position
                radius = radius if radius is not None else obj.radius
                held = [t for t in obj.tracks if self._live_verification(t)]
            assert position is not None and radius is not None
            held += [t for t in self._verifications_at(position, radius) if t not in held]
            same = [t for t in held if id_type(t) == v.type]
            if same:
                return "verification_add", same[0], (), False
            for track_id in held:  # another verification type: replaced
                other, number = TrackId.parse(track_id)
                self.trackers[other].delete(number)
            track_id = tracker.add_verification(msg.stamp, position, radius)
            return "verification_add", track_id, tuple(held), True
        assert v.id is not None
        parsed = TrackId.try_parse(v.id)
        tracker = self.trackers.get(parsed.type) if parsed is not None else None
        if (
            parsed is None
            or tracker is None
            or not tracker.config.verification
            or not parsed.number
        ):
            raise MessageError(
                f"verification.id = {v.id!r}: not the id of a verification track "
                f"(expected TYPE/NUMBER with TYPE one of {', '.join(self._verification_types())})"
            )
        if not tracker.delete(parsed.number):
            raise MessageError(f"verification.id = {v.id!r}: no such verification track")
        return "verification_delete", v.id, (), True

    def _check_attaches(self, obj: ObjectSnapshot, verification_type: str) -> None:
        """Refuse a verification by object id that the fusion rules would not put on that
        object (4.4: an exclusive type's objects hold only its tracks, e.g. a QR code's);
        it would become an object of its own beside it, not the operator's decision on it.

        Raises:
            MessageError: names the object, its type and why.
        """
        rules = self._rules
        index = {name: k for k, name in enumerate(rules.type_names)}
        types = frozenset(
            index[k] for k in map(id_type, obj.tracks)
            if k in index and not rules.verification[index[k]]
        )
        if type_allowed(rules, types, index[verification_type]):
            return
        why = sorted(rules.type_names[k] for k in types & rules.exclusive_types)
        raise MessageError(
            f"verification.object = {obj.id!r}: a {obj.type} object cannot hold a "
            f"{verification_type} ({', '.join(why) or 'its'} tracks are exclusive: such an "
            "object holds only tracks of that type, thesis 4.4), so the decision would not be on "
            "it; it is not a victim claim to confirm or reject (a victim at that place: add a "
            "verification by position, 'victim here' on the console's map)"
        )

    def _live_verification(self, track_id: str) -> bool:
        parsed = TrackId.try_parse(track_id)  # another robot's id (a team): not ours
        if parsed is None:
            return False
        feature_type, number = parsed
        tracker = self.trackers.get(feature_type)
        return (
            tracker is not None
            and tracker.config.verification
            and bool((tracker.table.number == number).any())
        )

    def _verifications_at(self, position: tuple[float, ...], radius: float) -> list[str]:
        """Verification tracks with exactly this position and radius (a re-sent add)."""
        out = []
        for tracker in self.trackers.values():
            if not tracker.config.verification or not len(tracker.table):
                continue
            t = tracker.table
            same = (t.position == position).all(axis=1) & (t.radius == radius)
            out.extend(tracker.track_id(int(n)) for n in t.number[same])
        return out

    def _verification_types(self) -> list[str]:
        return [n for n, t in self.trackers.items() if t.config.verification]

    # ------------------------------------------------------------------ output
    def tracks(self, include_tentative: bool = False) -> list[TrackSnapshot]:
        """The feature tracks that count (``min_features`` reached), all types in config order."""
        out: list[TrackSnapshot] = []
        for tracker in self.trackers.values():
            out.extend(tracker.tracks(include_tentative))
        return out

    def objects(self) -> list[ObjectSnapshot]:
        """The objects of the last fusion cycle (a pure read: it never fuses)."""
        return list(self._objects)

    def tracks_document(self) -> dict[str, Any]:
        """``tracks.json`` (DESIGN.md)."""
        return {"stamp": self.stamp, "tracks": [t.to_dict() for t in self.tracks()]}

    def objects_document(self) -> dict[str, Any]:
        """``objects.json`` (DESIGN.md)."""
        return {"stamp": self.stamp, "objects": [o.to_dict() for o in self.objects()]}

    # ------------------------------------------------------------------ fusion
    def fusion_tracks(self) -> list[FusionTrack]:
        """The tracks that count, as the object fusion sees them (type order, then age).

        Keys are ``type index << 40 | track number`` when every table is in
        number order (rows are appended with rising numbers and deleted in
        place, so they are): the same order as 0, 1, 2, ... (so the same
        fusion), but a track keeps its key from cycle to cycle, so the
        clusters that did not change are reused as they are (FusionCache).
        """
        track_weight = OBJECT_POSITION[self.config.fusion.position_method].weight
        out: list[FusionTrack] = []
        counted = [tracker.counted_rows() for tracker in self.trackers.values()]
        stable = all(
            bool((np.diff(tracker.table.number[rows]) > 0).all())
            for tracker, rows in zip(self.trackers.values(), counted, strict=True)
        )
        for k, tracker in enumerate(self.trackers.values()):
            t = tracker.table
            weight = tracker.config.fusion_weight
            rows = counted[k]
            columns = zip(
                t.number[rows].tolist(),
                tracker.positions_at(rows, self.stamp).tolist(),  # predicted to the fusion stamp
                t.radius[rows].tolist(),
                t.probability[rows].tolist(),
                position_variance(tracker, rows).tolist(),
                strict=True,
            )
            for number, position, radius, probability, variance in columns:
                out.append(
                    FusionTrack(
                        key=(k << 40) + number if stable else len(out),
                        id=tracker.track_id(number),
                        type_index=k,
                        position=tuple(position),  # type: ignore[arg-type]
                        radius=radius,
                        probability=probability,
                        weight=track_weight(weight, radius),
                        variance=variance,
                    )
                )
        return out

    def _fuse(self) -> tuple[ObjectSnapshot, ...]:
        tracks = self.fusion_tracks()
        chosen = fuse(self._rules, tracks, self._fusion_cache)
        reuse = self._reuse_inputs(tracks)
        sigs: list = []
        objects = []
        rows = None
        in_objects = None
        made: dict[int, tuple[Hypothesis, Any, ObjectSnapshot]] = {}
        for h in chosen:
            prev = self._made.get(id(h)) if reuse is not None else None
            if prev is not None and prev[0] is h and self._unchanged(h, *reuse):
                sig, obj = prev[1], prev[2]  # the same hypothesis, nothing it depends on changed
                objects.append(obj)
                sigs.append(sig)
                continue
            sig = signature(h.tracks, ordered=True)
            evidence = None
            if self._evidence is not None:  # the class depends on looks and sightings too
                if rows is None:
                    rows = track_rows(self.trackers)
                    in_objects = {t.id for h in chosen for t in h.tracks}
                ids = [t.id for t in h.tracks]
                evidence = object_evidence(
                    ids, self.trackers, self._evidence, rows, _InOtherObjects(in_objects, ids)
                )
                sig = (sig, tuple(sorted((k, tuple(v)) for k, v in evidence.items())))
            attributes = None
            if self._attributes is not None:
                attributes = object_attributes([t.id for t in h.tracks], self._attributes)
                sig = (sig, attributes_signature(attributes))
            obj = self._object_cache.get(sig)
            if obj is None:
                obj = self._make_object(h, evidence, attributes)
            objects.append(obj)
            sigs.append(sig)
        objects = self._assign_ids(objects)
        # kept with their ids: an object that keeps its id is reused as it is
        self._object_cache = dict(zip(sigs, objects, strict=True))
        for h, sig, obj in zip(chosen, sigs, objects, strict=True):
            made[id(h)] = (h, sig, obj)
        self._made, self._made_for = made, self._object_cache
        self._objects = sorted(objects, key=lambda o: ObjectId.parse(o.id).number)
        self._dirty = False
        self._last_fusion_stamp = self.stamp
        self.n_fusions += 1
        return tuple(self._objects)

    # -------------------------------------------------- what changed since the last cycle
    def _touch(self, batch: FeatureBatch, tracker: FeatureTracker, result: BatchResult) -> None:
        """Note the tracks whose looks, sightings or attributes this batch may have changed:
        its tracker's assigned, created, unseen, deleted and merged tracks, and every track
        of the other types inside its field of view (a superset of what the evidence
        counter counts: occlusion left out). A merge also re-points the sightings the
        absorbed track owned at other tracks' places to the kept one: both count as owners
        that moved."""
        for kept, absorbed in result.merged:
            ids = (tracker.track_id(kept), tracker.track_id(absorbed))
            self._touched.update(ids)
            self._owners_moved.update(ids)
        touched = self._touched
        numbers = (*result.assigned.values(), *result.created, *result.unseen, *result.deleted)
        touched.update(tracker.track_id(int(n)) for n in numbers)
        if batch.sensor.fov is None:
            return
        for other in self.trackers.values():
            if other is tracker or other.config.verification or not len(other):
                continue
            inside = points_in_view(batch.sensor, other.table.position)
            touched.update(other.track_id(int(n)) for n in other.table.number[inside].tolist())

    def _reuse_inputs(self, tracks: list[FusionTrack]) -> tuple | None:
        """What :meth:`_unchanged` needs, or None when nothing may be reused this cycle
        (the object cache was emptied, as a full fusion or a team cycle does)."""
        counted = {t.id for t in tracks} if self._evidence is not None else set()
        # sightings owned by a track that became counted or was deleted move in or out
        # of "the tracks of other objects" (every counted track is in some object)
        status_changed = (counted ^ self._counted) | self._owners_moved
        self._counted, self._owners_moved = counted, set()
        touched, self._touched = self._touched, set()
        if self._object_cache is not self._made_for:
            return None
        return touched, status_changed

    def _unchanged(self, h: Hypothesis, touched: set[str], status_changed: set[str]) -> bool:
        """Whether the object of ``h`` (the same hypothesis as last cycle) is still the same:
        without evidence and attributes it depends on ``h`` alone; with them, on its
        tracks' looks, sightings and attributes, and their owners' place in objects."""
        if self._evidence is None and self._attributes is None:
            return True
        ids = [t.id for t in h.tracks]
        if not touched.isdisjoint(ids):
            return False
        if status_changed and self._evidence is not None:
            for track_id in ids:
                if not status_changed.isdisjoint(self._evidence.owned(track_id)):
                    return False
        return True

    def _make_object(
        self,
        h: Hypothesis,
        evidence: dict[str, tuple[int, int]] | None = None,
        attributes: dict[str, float] | None = None,
    ) -> ObjectSnapshot:
        cfg = self.config.fusion
        position, radius = OBJECT_POSITION[cfg.position_method].estimate(h.tracks)
        probability = OBJECT_PROBABILITY[cfg.probability_method].combine(
            [t.probability for t in h.tracks]
        )
        object_type, scores = self._classify(h, evidence, attributes)
        return ObjectSnapshot(
            id="",
            type=object_type,
            position=tuple(float(c) for c in position),  # type: ignore[arg-type]
            radius=float(radius),
            probability=float(probability),
            scores=scores,
            tracks=tuple(t.id for t in h.tracks),
        )

    def object_evidence(self, track_ids: list[str]) -> dict[str, tuple[int, int]]:
        """(looks, sightings) per feature type for an object of these tracks (evidence.py).

        Raises:
            VictimFusionError: the config's ``classify.method`` is not ``evidence``.
        """
        if self._evidence is None:
            raise VictimFusionError(
                "object evidence is counted only with classify.method: evidence "
                f"(this config: {self.config.classify.method})"
            )
        elsewhere = {t for o in self._objects for t in o.tracks}.difference(track_ids)
        return object_evidence(list(track_ids), self.trackers, self._evidence, elsewhere=elsewhere)

    def _classify(
        self,
        h: Hypothesis,
        evidence: dict[str, tuple[int, int]] | None = None,
        attributes: dict[str, float] | None = None,
    ) -> tuple[str, dict[str, float]]:
        """Eq. 4.29/4.30, or contrary evidence (classify.method: evidence) without verification.

        ``evidence``: the object's (looks, sightings) as :meth:`_fuse` counted them
        (with the sightings of other objects' tracks left out); counted here if None.
        """
        names = self._rules.type_names
        types = [names[t.type_index] for t in h.tracks]
        verified = any(self.trackers[n].config.verification for n in types)
        if self._evidence is not None and not verified:
            if evidence is None:
                evidence = object_evidence([t.id for t in h.tracks], self.trackers, self._evidence)
            if attributes is None and self._attributes is not None:
                attributes = object_attributes([t.id for t in h.tracks], self._attributes)
        else:
            evidence = attributes = None  # a verified object: eq. 4.29/4.30 (4.6)
        pairs = zip(types, h.tracks, strict=True)
        return classifier(self.config).classify(
            self.config, [(n, t.probability) for n, t in pairs], evidence, attributes
        )

    def _assign_ids(self, objects: list[ObjectSnapshot]) -> list[ObjectSnapshot]:
        """Keep object ids stable across fusion cycles (returned in the order given).

        A new object takes the id of the previous object it shares the most
        tracks with (an operator who verified "object/2" finds it again).
        """
        owners: dict[str, list[int]] = defaultdict(list)  # track id -> previous objects
        for j, o in enumerate(self._objects):
            for track_id in o.tracks:
                owners[track_id].append(j)
        overlaps = []  # (-shared tracks, previous index, new index): most shared first
        for i, obj in enumerate(objects):
            shared: dict[int, int] = defaultdict(int)
            for track_id in obj.tracks:
                for j in owners.get(track_id, ()):
                    shared[j] += 1
            overlaps.extend((-n, j, i) for j, n in shared.items())
        overlaps.sort()
        ids: dict[int, str] = {}
        taken: set[int] = set()
        for _, j, i in overlaps:
            if i not in ids and j not in taken:
                ids[i] = self._objects[j].id
                taken.add(j)
        out = []
        for i, obj in enumerate(objects):
            if i not in ids:
                ids[i] = str(ObjectId.of(self._next_object))
                self._next_object += 1
            out.append(obj if obj.id == ids[i] else replace(obj, id=ids[i]))
        return out


class _InOtherObjects(Set):
    """The tracks of all objects but one (``in_objects - ids``) without building that set:
    a cycle with many objects asks it once per object (quadratic as a set)."""

    def __init__(self, in_objects: set[str], ids: list[str]) -> None:
        self._all = in_objects
        self._own = set(ids)

    def __contains__(self, track_id: object) -> bool:
        return track_id in self._all and track_id not in self._own

    def __iter__(self) -> Iterator[str]:
        return (t for t in self._all if t not in self._own)

    def __len__(self) -> int:
        return len(self._all) - len(self._own & self._all)


def position_variance(tracker: FeatureTracker, rows: np.ndarray) -> np.ndarray:
    """Per-axis variance (m^2) of the position estimate of the tracks in ``rows`` (4.3.1).

    ``kalman`` / ``cv_kalman``: the filter's position covariance (eq. 4.17; for
    ``cv_kalman`` H P H^T), mean over the axes. ``mean``: one measurement's
    variance (0.01 m^2, or the position settings' ``measurement_variance``) over
    the number of features averaged. ``static``: one measurement's variance.
    """
    return tracker.position.position_variance(tracker.table, rows)


def evidence_counter(config: Config) -> EvidenceCounter | None:
    """The looks/sightings counter of ``classify.method: evidence`` (None for ``thesis``)."""
    if not classifier(config).counts_evidence:
        return None
    return EvidenceCounter(config.classify.evidence_score)


def _without_duplicate_features(batch: FeatureBatch) -> FeatureBatch:
    """The batch with identical features (a detector bug) counted once, first one kept."""
    if len(batch.features) < 2:
        return batch
    unique = tuple(dict.fromkeys(batch.features))
    if len(unique) == len(batch.features):
        return batch
    return batch.model_copy(update={"features": unique})


def load_occlusion(map_config: MapConfig) -> MapOcclusionTest | None:
    """The occlusion test through the map of a config's ``map:`` section (4.3, 5.1, 7.1).

    Returns:
        None when the section names no file.

    Raises:
        GeometryError: the map cannot be loaded.
    """
    if map_config.file is None:
        return None
    from .geometry.visibility import OcclusionTest as RayOcclusion
    from .geometry.visibility import load_map

    m = map_config
    caster = load_map(m.file, kind=m.kind, floor=m.floor, ceiling=m.ceiling)
    return RayOcclusion(caster, unknown_occludes=m.unknown_occludes)
