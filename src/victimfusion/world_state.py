"""The world model's state as plain, versioned data: what a snapshot stores.

:meth:`WorldModel.state() <victimfusion.world.WorldModel.state>` returns a
``dict`` of JSON values and NumPy number arrays (the arrays go into the
snapshot's ``.npz`` through :mod:`victimfusion.runtime.statecodec`);
:meth:`WorldModel.from_state() <victimfusion.world.WorldModel.from_state>`
(or :meth:`~victimfusion.world.WorldModel.restore` on an existing model)
takes it back. The field names below are the file format, not the classes'
private attributes, so a refactoring inside the world model cannot change
what an old snapshot means.

Schema ``victimfusion-world``, version 1::

    schema, version       "victimfusion-world", 1
    feature_types         the config's feature type names, in order
    stamp                 the stream's time (float or null)
    n_handled, n_fusions  counters
    next_object           the number the next new object gets (object/N)
    dirty                 something changed since the last fusion cycle
    last_fusion_stamp     stamp of the last fusion cycle (float or null)
    objects               the last cycle's objects (ObjectSnapshot.to_dict())
    trackers              type -> {next_number, columns, text, extra, merging_since}
                          columns: number, position, radius, n_features, n_visible,
                          probability, log_odds, kalman_variance, first_stamp,
                          last_stamp (arrays, one row per live track);
                          text: list (str or null); extra: the position
                          estimator's columns (cv_kalman); merging_since:
                          [[older, younger, stamp], ...] (feature_types.*.merge)
    evidence              classify.method evidence: {counts, owned, alias, batches}, else null
    attributes            classify.method evidence: {sums, max_temperature}, else null
    recent                the batches kept to recognise a re-sent one:
                          [[detector, stamp, [FeatureBatch as JSON, ...]], ...]

Caches (the fusion search's clusters, the objects of unchanged clusters, the
evidence counter's view answers) are not state: they hold results that are
recomputed exactly, so a restored model goes on exactly as the original.

A state of another schema or version (an older snapshot) is a
:class:`WorldStateError` naming what it found and what is read; a journal then
replays its inputs from the start instead (:mod:`victimfusion.runtime.journal`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import VictimFusionError
from .messages import FeatureBatch, ObjectSnapshot, message_to_dict, parse_message

if TYPE_CHECKING:
    from .tracking.tracker import FeatureTracker
    from .world import WorldModel

__all__ = ["SCHEMA", "VERSION", "WorldStateError", "load_world_state", "world_state"]

#: The ``schema`` field of a world model's state.
SCHEMA = "victimfusion-world"
#: The version of the schema written now (and the only one read).
VERSION = 1

#: Number columns of a tracker's table, with their row shape and kind.
_COLUMNS: dict[str, tuple[tuple[int, ...], str]] = {
    "number": ((), "i"),
    "position": ((3,), "f"),
    "radius": ((), "f"),
    "n_features": ((), "i"),
    "n_visible": ((), "i"),
    "probability": ((), "f"),
    "log_odds": ((), "f"),
    "kalman_variance": ((4,), "f"),
    "first_stamp": ((), "f"),
    "last_stamp": ((), "f"),
}


class WorldStateError(VictimFusionError, ValueError):
    """A world model state that cannot be loaded: another schema or version, another
    config's feature types, or a damaged field (the message names it)."""


# ---------------------------------------------------------------------- writing
def world_state(world: WorldModel) -> dict[str, Any]:
    """The state of ``world`` (see the module docstring); copies, so it stays as it is."""
    evidence = world._evidence
    attributes = world._attributes
    return {
        "schema": SCHEMA,
        "version": VERSION,
        "feature_types": list(world.trackers),
        "stamp": world.stamp,
        "n_handled": world.n_handled,
        "n_fusions": world.n_fusions,
        "next_object": world._next_object,
        "dirty": world._dirty,
        "last_fusion_stamp": world._last_fusion_stamp,
        "objects": [o.to_dict() for o in world._objects],
        "trackers": {name: tracker_state(t) for name, t in world.trackers.items()},
        "evidence": None if evidence is None else {
            "counts": {k: {t: list(c) for t, c in v.items()} for k, v in evidence._counts.items()},
            "owned": {k: dict(v) for k, v in evidence._owned.items()},
            "alias": dict(evidence._alias),
            "batches": evidence._batches,
        },
        "attributes": None if attributes is None else {
            "sums": {k: {a: list(c) for a, c in v.items()} for k, v in attributes._sums.items()},
            "max_temperature": dict(attributes._max_t),
        },
        "recent": [
            [detector, stamp, [message_to_dict(b) for b in batches]]
            for (detector, stamp), batches in world._recent.items()
        ],
    }


def tracker_state(tracker: FeatureTracker) -> dict[str, Any]:
    """One tracker's part of the state."""
    t = tracker.table
    merger = tracker._merger
    return {
        "next_number": tracker._next_number,
        "columns": {name: getattr(t, name).copy() for name in _COLUMNS},
        "text": t.text.tolist(),
        "extra": {name: col.copy() for name, col in t.extra.items()},
        "merging_since": [] if merger is None else [
            [a, b, since] for (a, b), since in merger._since.items()
        ],
    }


# ---------------------------------------------------------------------- reading
def load_world_state(world: WorldModel, state: Any) -> None:
    """Give ``world`` (built from the same config) the state ``state``.

    Everything is checked before anything changes: on an error ``world`` is as it was.

    Raises:
        WorldStateError: another schema or version, other feature types, a damaged field.
    """
    try:
        checked = _checked(world, state)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as exc:
        if isinstance(exc, WorldStateError):
            raise
        raise WorldStateError(f"a damaged state: {type(exc).__name__}: {exc}") from None
    tables, objects, recent, scalars, dirty, ev, at = checked

    # --- checked: now change the world model
    for name, (table, next_number, since) in tables.items():
        tracker = world.trackers[name]
        tracker.table = table
        tracker._next_number = next_number
        tracker.position.attach(table)  # columns an old table lacks (none in version 1)
        tracker._by_text = {}
        if tracker.config.text_match:
            for number, text in zip(table.number.tolist(), table.text.tolist(), strict=True):
                tracker._by_text.setdefault(text, []).append(number)
        if tracker._merger is not None:
            tracker._merger._since = since
            if hasattr(tracker._merger, "_partners"):  # its index of the pairs: rebuilt
                partners: dict[int, set[int]] = {}
                for a, b in since:
                    partners.setdefault(a, set()).add(b)
                    partners.setdefault(b, set()).add(a)
                tracker._merger._partners = partners
    world._objects = objects
    world._recent = recent
    world.stamp = scalars["stamp"]
    world.n_handled = scalars["n_handled"]
    world.n_fusions = scalars["n_fusions"]
    world._next_object = scalars["next_object"]
    world._last_fusion_stamp = scalars["last_fusion_stamp"]
    world._dirty = dirty
    world._fusion_cache = type(world._fusion_cache)()
    world._object_cache = {}
    # what the incremental fusion remembers of the last cycle: forgotten, so the next
    # cycle computes every object afresh (the same objects)
    world._made, world._made_for = {}, None
    world._touched, world._counted, world._owners_moved = set(), set(), set()
    if ev is not None:
        counter = world._evidence
        counter._counts, counter._owned, counter._alias, counter._batches = ev
        counter._view_key, counter._view_cache = None, None
    if at is not None:
        world._attributes._sums, world._attributes._max_t = at


def _checked(world: WorldModel, state: Any) -> tuple:
    """Every part of ``state`` checked and converted; nothing of ``world`` changed."""
    s = _mapping(state, "state")
    schema, version = s.get("schema"), s.get("version")
    if schema != SCHEMA or version != VERSION:
        raise WorldStateError(
            f"state schema {schema!r} version {version!r}: this victimfusion reads "
            f"{SCHEMA!r} version {VERSION} only (a snapshot of another version; its journal "
            "replays instead)"
        )
    types = s.get("feature_types")
    if types != list(world.trackers):
        raise WorldStateError(
            f"state.feature_types = {types!r}: the config has {list(world.trackers)!r} "
            "(a snapshot of a run with another config)"
        )
    trackers = _mapping(s.get("trackers"), "state.trackers")
    if sorted(trackers) != sorted(world.trackers):
        raise WorldStateError(f"state.trackers: types {sorted(trackers)}, expected "
                              f"{sorted(world.trackers)}")
    tables = {name: _tracker_parts(world.trackers[name], trackers[name], f"state.trackers.{name}")
              for name in world.trackers}
    objects = [_object(o, f"state.objects[{i}]") for i, o in enumerate(_list(s.get("objects"),
                                                                           "state.objects"))]
    recent = _recent(s.get("recent"))
    evidence = s.get("evidence")
    attributes = s.get("attributes")
    if (evidence is None) != (world._evidence is None):
        raise WorldStateError("state.evidence: present without classify.method evidence, or "
                              "missing with it (a snapshot of another config)")
    if (attributes is None) != (world._attributes is None):
        raise WorldStateError("state.attributes: present without classify.method evidence, or "
                              "missing with it (a snapshot of another config)")
    scalars = {
        "stamp": _number_or_none(s.get("stamp"), "state.stamp"),
        "n_handled": _int(s.get("n_handled"), "state.n_handled"),
        "n_fusions": _int(s.get("n_fusions"), "state.n_fusions"),
        "next_object": _int(s.get("next_object"), "state.next_object", minimum=1),
        "last_fusion_stamp": _number_or_none(s.get("last_fusion_stamp"),
                                             "state.last_fusion_stamp"),
    }
    dirty = s.get("dirty")
    if not isinstance(dirty, bool):
        raise WorldStateError(f"state.dirty = {dirty!r}: expected true or false")
    ev = None if evidence is None else _evidence(evidence)
    at = None if attributes is None else _attributes(attributes)
    return tables, objects, recent, scalars, dirty, ev, at


def _tracker_parts(tracker: FeatureTracker, state: Any, where: str) -> tuple[Any, int, dict]:
    from .tracking.table import TrackTable

    s = _mapping(state, where)
    columns = _mapping(s.get("columns"), f"{where}.columns")
    arrays: dict[str, np.ndarray] = {}
    n: int | None = None
    for name, (shape, kind) in _COLUMNS.items():
        value = columns.get(name)
        if not isinstance(value, np.ndarray) or value.dtype.kind not in ("iu" if kind == "i"
                                                                         else "iuf"):
            raise WorldStateError(f"{where}.columns.{name}: expected an array of "
                                  f"{'integers' if kind == 'i' else 'numbers'}, got "
                                  f"{type(value).__name__} {getattr(value, 'dtype', '')}")
        if value.shape[1:] != shape or (n is not None and len(value) != n):
            raise WorldStateError(f"{where}.columns.{name}: shape {value.shape}, expected "
                                  f"({n if n is not None else 'n'}, {', '.join(map(str, shape))})")
        n = len(value)
        arrays[name] = value.astype(np.int64 if kind == "i" else float)
    assert n is not None
    text = _list(s.get("text"), f"{where}.text")
    if len(text) != n or not all(t is None or isinstance(t, str) for t in text):
        raise WorldStateError(f"{where}.text: expected {n} strings or nulls")
    text_array = np.empty(n, dtype=object)
    text_array[:] = text
    number = arrays["number"]
    if n and (number.min() < 1 or not bool((np.diff(number) > 0).all())):
        raise WorldStateError(f"{where}.columns.number: track numbers must be >= 1 and rising")
    next_number = _int(s.get("next_number"), f"{where}.next_number", minimum=1)
    if n and next_number <= int(number.max()):
        raise WorldStateError(f"{where}.next_number = {next_number}: not above the highest "
                              f"track number {int(number.max())}")
    extra = {}
    for name, col in _mapping(s.get("extra"), f"{where}.extra").items():
        if not isinstance(col, np.ndarray) or col.dtype.kind not in "iuf" or len(col) != n:
            raise WorldStateError(f"{where}.extra.{name}: expected an array of {n} numeric rows")
        extra[str(name)] = col.astype(float)
    since: dict[tuple[int, int], float] = {}
    for i, entry in enumerate(_list(s.get("merging_since", []), f"{where}.merging_since")):
        if (not isinstance(entry, list) or len(entry) != 3
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in entry[:2])
                or not isinstance(entry[2], (int, float)) or isinstance(entry[2], bool)):
            raise WorldStateError(f"{where}.merging_since[{i}] = {entry!r}: expected "
                                  "[older, younger, stamp]")
        since[(entry[0], entry[1])] = float(entry[2])
    table = TrackTable(**arrays, text=text_array, extra=extra)
    return table, next_number, since


def _object(value: Any, where: str) -> ObjectSnapshot:
    d = _mapping(value, where)
    try:
        return ObjectSnapshot(
            id=str(d["id"]),
            type=str(d["type"]),
            position=tuple(float(c) for c in d["position"]),  # type: ignore[arg-type]
            radius=float(d["radius"]),
            probability=float(d["probability"]),
            scores={str(k): float(v) for k, v in _mapping(d["scores"], where).items()},
            tracks=tuple(str(t) for t in d["tracks"]),
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise WorldStateError(f"{where}: not an object ({type(exc).__name__}: {exc})") from None


def _recent(value: Any) -> Any:
    from collections import OrderedDict

    out: OrderedDict[tuple[str, float], list[FeatureBatch]] = OrderedDict()
    for i, entry in enumerate(_list(value, "state.recent")):
        where = f"state.recent[{i}]"
        if not isinstance(entry, list) or len(entry) != 3 or not isinstance(entry[0], str):
            raise WorldStateError(f"{where}: expected [detector, stamp, [batches]]")
        batches = []
        for j, b in enumerate(_list(entry[2], where)):
            try:
                msg = parse_message(b)
            except VictimFusionError as exc:
                raise WorldStateError(f"{where}[{j}]: {exc}") from None
            if not isinstance(msg, FeatureBatch):
                raise WorldStateError(f"{where}[{j}]: not a FeatureBatch")
            batches.append(msg)
        out[(entry[0], _number_or_none(entry[1], where))] = batches  # type: ignore[index]
    return out


def _evidence(value: Any) -> tuple[dict, dict, dict, int]:
    s = _mapping(value, "state.evidence")
    counts = {
        str(k): {str(t): [int(c[0]), int(c[1])] for t, c in _mapping(v, "state.evidence").items()}
        for k, v in _mapping(s.get("counts"), "state.evidence.counts").items()
    }
    owned = {str(k): {str(o): int(n) for o, n in _mapping(v, "state.evidence.owned").items()}
             for k, v in _mapping(s.get("owned"), "state.evidence.owned").items()}
    alias = {str(k): str(v) for k, v in _mapping(s.get("alias"), "state.evidence.alias").items()}
    return counts, owned, alias, _int(s.get("batches"), "state.evidence.batches")


def _attributes(value: Any) -> tuple[dict, dict]:
    s = _mapping(value, "state.attributes")
    sums = {
        str(k): {str(a): [float(c[0]), float(c[1])] for a, c in
                 _mapping(v, "state.attributes.sums").items()}
        for k, v in _mapping(s.get("sums"), "state.attributes.sums").items()
    }
    max_t = {str(k): float(v) for k, v in
             _mapping(s.get("max_temperature"), "state.attributes.max_temperature").items()}
    return sums, max_t


def _mapping(value: Any, where: str) -> dict:
    if not isinstance(value, dict):
        raise WorldStateError(f"{where}: expected a mapping, got {type(value).__name__}")
    return value


def _list(value: Any, where: str) -> list:
    if not isinstance(value, list):
        raise WorldStateError(f"{where}: expected a list, got {type(value).__name__}")
    return value


def _int(value: Any, where: str, minimum: int = 0) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise WorldStateError(f"{where} = {value!r}: expected an integer >= {minimum}")
    return int(value)


def _number_or_none(value: Any, where: str) -> float | None:
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise WorldStateError(f"{where} = {value!r}: expected a number or null")
    return float(value)
