"""Snapshots in the safe format (JSON + npz): round trip, refusals, fallback to the journal."""

from __future__ import annotations

import collections
import json
import pickle
import sqlite3

import numpy as np
import pytest

from victimfusion.config import load_config
from victimfusion.console.state import ConsoleState
from victimfusion.runtime.journal import (
    Journal,
    SnapshotError,
    Snapshots,
    journal_inputs,
    latest_snapshot,
    restore_world,
    usable_snapshot,
)
from victimfusion.runtime.loop import Input, run
from victimfusion.runtime.statecodec import StateCodecError, decode_state, encode_state
from victimfusion.world import WorldModel

from .test_runtime_pieces import _stream


def _verification(stamp: float) -> Input:
    return Input("op", message={"stamp": stamp, "verification": {
        "action": "add", "type": "verified_victim", "position": [3.0, 1.0, 0.3], "radius": 0.3}})


def _journaled(tmp_path, n=13, every=5):
    items = _stream(n)
    items.insert(4, _verification(2.0))
    world, state = WorldModel(), ConsoleState(load_config())
    journal = Journal(tmp_path)
    run(items, world, [journal, state, Snapshots(journal, every=every, extra=state.save)])
    return world


def test_plain_data_arrays_and_shared_references_come_back():
    shared = [1, 2]
    texts = np.empty(2, dtype=object)
    texts[:] = ["qr-1", None]
    value = {
        "t": (1, 2.5, float("inf")), (3, "k"): {4, 5}, "d": collections.deque([1], maxlen=3),
        "od": collections.OrderedDict(a=1), "c": collections.Counter(x=2), "a": np.arange(6.0),
        "texts": texts, "b": b"\x00\xff", "s1": shared, "s2": shared, "n": np.float32(0.5),
    }
    doc, arrays = encode_state(value)
    back = decode_state(doc, arrays)
    assert back["t"] == (1, 2.5, float("inf")) and back[(3, "k")] == {4, 5}
    assert back["d"].maxlen == 3 and list(back["d"]) == [1]
    assert isinstance(back["od"], collections.OrderedDict) and back["c"]["x"] == 2
    assert np.array_equal(back["a"], value["a"]) and list(back["texts"]) == ["qr-1", None]
    assert back["b"] == b"\x00\xff" and back["n"].dtype == np.float32
    assert back["s1"] is back["s2"]


def test_what_is_not_data_is_refused_when_saving_with_where_it_sits():
    import threading

    with pytest.raises(StateCodecError, match=r"state\['lock'\].*cannot be saved"):
        encode_state({"lock": threading.Lock()})
    with pytest.raises(StateCodecError, match="function"):
        encode_state({"f": lambda: 1})


@pytest.mark.parametrize("node", [
    {"class": "os:system"},
    {"class": "builtins:eval", "attrs": {}},
    {"function": "os:system"},
    {"function": "victimfusion.world:WorldModel"},
    {"function": "victimfusion.runtime.files:atomic_write_text"},
    {"enum": "subprocess:Popen", "value": 1},
    {"items": [], "kind": "defaultdict", "factory": "eval"},
    {"float": "1e999999"},
])
def test_a_foreign_document_names_what_it_refused_and_runs_nothing(node):
    doc = json.dumps({"format": "victimfusion-state/1", "state": node}).encode()
    with pytest.raises(StateCodecError):
        decode_state(doc, None)


def test_a_pickle_is_not_a_state_document():
    with pytest.raises(StateCodecError, match="not a state document"):
        decode_state(pickle.dumps({"a": 1}), None)


def test_the_world_model_round_trips_and_goes_on_the_same(tmp_path):
    world = _journaled(tmp_path)
    seq, saved, extra = latest_snapshot(tmp_path)
    resumed = WorldModel()
    restore_world(resumed, saved)
    assert isinstance(extra["sightings"].first, dict)
    run(list(journal_inputs(tmp_path, after=seq)), resumed, [])
    assert resumed.objects_document() == world.objects_document()
    assert any(o["type"] == "verified_victim" for o in world.objects_document()["objects"])


@pytest.mark.parametrize("damage", ["truncated", "foreign class", "not a world"])
def test_a_damaged_snapshot_is_a_snapshot_error_and_the_journal_is_replayed(tmp_path, damage):
    world = _journaled(tmp_path)
    db = sqlite3.connect(tmp_path / "journal.sqlite")
    seq, doc = db.execute(
        "SELECT seq, document FROM state_snapshots ORDER BY seq DESC LIMIT 1").fetchone()
    if damage == "truncated":
        doc = doc[: len(doc) // 2]
    elif damage == "foreign class":
        doc = json.dumps({"format": "victimfusion-state/1", "state": {
            "items": [["world", {"class": "subprocess:Popen", "attrs": {}}]]}}).encode()
    else:
        doc, _ = encode_state({"world": [1, 2], "extra": None})
    db.execute("UPDATE state_snapshots SET document = ? WHERE seq = ?", (doc, seq))
    db.commit()
    db.close()
    with pytest.raises(SnapshotError, match=f"snapshot at entry {seq}"):
        latest_snapshot(tmp_path)
    said: list[str] = []
    assert usable_snapshot(tmp_path, said.append) is None
    assert said and said[0].startswith("SnapshotError:") and "whole journal" in said[0]
    replayed = WorldModel()
    run(list(journal_inputs(tmp_path)), replayed, [])
    assert replayed.objects_document() == world.objects_document()


def test_an_old_pickled_snapshot_table_is_never_read(tmp_path):
    _journaled(tmp_path, every=10**6)  # no snapshot of the new kind
    db = sqlite3.connect(tmp_path / "journal.sqlite")
    db.execute("CREATE TABLE snapshots (seq INTEGER PRIMARY KEY, wall_time REAL, world BLOB, "
               "extra BLOB)")
    db.execute("INSERT INTO snapshots VALUES (1, 0, ?, NULL)", (pickle.dumps(WorldModel()),))
    db.commit()
    db.close()
    assert latest_snapshot(tmp_path) is None


def test_a_snapshot_of_before_the_versioned_state_is_named_and_the_journal_replays(tmp_path):
    world = _journaled(tmp_path)
    db = sqlite3.connect(tmp_path / "journal.sqlite")
    seq = db.execute("SELECT max(seq) FROM state_snapshots").fetchone()[0]
    old = WorldModel()  # the old format: the world model object itself, attribute by attribute
    doc, arrays = encode_state({"world": old, "extra": None})
    db.execute("UPDATE state_snapshots SET document = ?, arrays = ? WHERE seq = ?",
               (doc, arrays, seq))
    db.commit()
    db.close()
    with pytest.raises(SnapshotError, match=f"entry {seq} is of an older version"):
        latest_snapshot(tmp_path)
    said: list[str] = []
    assert usable_snapshot(tmp_path, said.append) is None and "whole journal" in said[0]
    replayed = WorldModel()
    run(list(journal_inputs(tmp_path)), replayed, [])
    assert replayed.objects_document() == world.objects_document()


def test_a_snapshot_stores_the_explicit_state_not_the_attributes(tmp_path):
    _journaled(tmp_path)
    db = sqlite3.connect(tmp_path / "journal.sqlite")
    doc = db.execute("SELECT document FROM state_snapshots ORDER BY seq DESC").fetchone()[0]
    db.close()
    assert b"victimfusion.world:WorldModel" not in doc and b"_next_object" not in doc
    seq, saved, _ = latest_snapshot(tmp_path)
    assert saved["schema"] == "victimfusion-world" and saved["version"] == 1


def test_a_snapshot_that_does_not_fit_the_config_is_not_used_and_the_journal_replays(tmp_path):
    world = _journaled(tmp_path)
    seq, saved, extra = latest_snapshot(tmp_path)
    saved["trackers"]["face"]["columns"]["radius"] = saved["trackers"]["face"]["columns"][
        "radius"][:0]  # valid JSON, wrong shape: found only by restoring it
    doc, arrays = encode_state({"world": saved, "extra": extra})
    db = sqlite3.connect(tmp_path / "journal.sqlite")
    db.execute("UPDATE state_snapshots SET document = ?, arrays = ? WHERE seq = ?",
               (doc, arrays, seq))
    db.commit()
    db.close()
    said: list[str] = []
    assert usable_snapshot(tmp_path, said.append, load_config()) is None
    assert "columns.radius" in said[0] and "whole journal" in said[0]
    replayed = WorldModel()
    run(list(journal_inputs(tmp_path)), replayed, [])
    assert replayed.objects_document() == world.objects_document()
