"""Pacing, the operator inbox merged into the source, and the journal (real SQLite)."""

from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.helpers import batch
from victimfusion.errors import ConfigError, MessageError
from victimfusion.runtime import Input, run
from victimfusion.runtime.journal import (
    Journal,
    JournalError,
    journal_inputs,
    resume_position,
    stored_meta,
    verification_records,
)
from victimfusion.runtime.merge import InboxClosed, OperatorInbox, with_operator
from victimfusion.runtime.pacing import Pacer, paced
from victimfusion.world import WorldModel

SRC = Path(__file__).resolve().parents[2] / "src"


def _stream(n: int = 12, step: float = 0.5) -> list[Input]:
    """A face seen again and again in front of the sensor."""
    return [
        Input(f"s:{i + 1}", message=batch(i * step, "face", [((2.0, 0.0, 0.3), 0.1)]))
        for i in range(n)
    ]


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds


def test_pacer_follows_the_stamps_at_the_rate():
    clock = FakeClock()
    pacer = Pacer(2.0, clock)
    assert pacer.delay(10.0) == 0.0  # the first stamp starts the clock
    assert pacer.delay(12.0) == pytest.approx(1.0)  # 2 s of stream at 2x = 1 s
    clock.now += 0.25
    assert pacer.delay(12.0) == pytest.approx(0.75)
    assert pacer.delay(9.0) == 0.0  # backwards: at once
    assert pacer.delay(None) == 0.0
    clock.now += 10.0
    assert pacer.delay(13.0) == 0.0  # behind: at once
    with pytest.raises(ConfigError, match="finite number > 0"):
        Pacer(0.0)


def test_paced_sleeps_until_each_stamp_is_due():
    clock = FakeClock()
    sleeps: list[float] = []

    def sleep(s: float) -> None:
        sleeps.append(s)
        clock.sleep(s)

    items = list(paced(_stream(5, 1.0), 4.0, sleep=sleep, clock=clock))
    assert [i.where for i in items] == [f"s:{k}" for k in range(1, 6)]
    assert sleeps == pytest.approx([0.25] * 4)
    assert list(paced(_stream(3), None)) == _stream(3)


def test_operator_messages_go_through_the_loop_and_get_their_results():
    inbox = OperatorInbox()
    world = WorldModel()
    source = iter(_stream(8))
    first = list(zip(range(6), source, strict=False))
    replies: dict[str, object] = {}

    def merged():
        yield from (item for _, item in first)
        # the operator acts while the source is being read
        replies["good"] = inbox.submit(
            {
                "stamp": 3.0,
                "verification": {"action": "add", "type": "verified_victim", "object": "object/1"},
            }
        )
        replies["bad"] = inbox.submit(
            {
                "stamp": 3.0,
                "verification": {
                    "action": "add",
                    "type": "face",
                    "position": [1, 1, 0],
                    "radius": 0.2,
                },
            }
        )
        inbox.close()  # the merged source ends once the source and the inbox are empty
        yield from source

    merged_source = with_operator(merged(), inbox)
    run(merged_source, world, [inbox.replies])
    update = replies["good"].result(timeout=1)
    assert update.kind == "verification_add" and update.track_id == "verified_victim/1"
    assert any("verified_victim/1" in o.tracks for o in update.objects)
    with pytest.raises(MessageError, match="not a verification type"):
        replies["bad"].result(timeout=1)
    assert merged_source.position == 8 and merged_source.source_done
    with pytest.raises(InboxClosed):
        inbox.submit({"stamp": 4.0, "verification": {"action": "delete", "id": "x/1"}})


def test_the_merged_source_waits_for_the_operator_after_the_source_and_while_paced():
    inbox = OperatorInbox()
    world = WorldModel()
    got: list = []
    done = threading.Event()

    def operator():
        # the source (paced at 20x: 0.25 s of wall time) has 6 inputs over 5 s of stream time
        got.append(
            inbox.submit(
                {
                    "stamp": 0.1,
                    "verification": {
                        "action": "add",
                        "type": "verified_victim",
                        "position": [3, 3, 0],
                        "radius": 0.3,
                    },
                }
            )
        )
        done.wait(10)
        got.append(
            inbox.submit(
                {"stamp": 9.0, "verification": {"action": "delete", "id": "verified_victim/1"}}
            )
        )
        got[-1].result(timeout=10)
        inbox.close()

    merged = with_operator(
        _stream(6, 1.0), inbox, rate=20.0, poll_seconds=0.02, on_source_done=done.set
    )
    thread = threading.Thread(target=operator)
    thread.start()
    stats = run(merged, world, [inbox.replies])
    thread.join(10)
    assert stats.accepted == 8
    assert got[0].result().track_id == "verified_victim/1"
    assert got[1].result().kind == "verification_delete"


def test_pending_operator_messages_fail_when_the_run_ends():
    inbox = OperatorInbox()
    future = inbox.submit({"stamp": 0.0, "verification": {"action": "delete", "id": "x/1"}})
    run(iter(()), WorldModel(), [inbox.replies])  # the loop never pulled the message
    with pytest.raises(InboxClosed):
        future.result(timeout=1)


def test_journal_records_accepted_inputs_and_replays_to_the_same_state(tmp_path):
    items = _stream(10)
    items.insert(3, Input("s:bad", message={"stamp": 1.0, "feature_type": "nope"}))
    items.append(
        Input(
            "op",
            message={
                "stamp": 6.0,
                "verification": {"action": "add", "type": "verified_victim", "object": "object/1"},
            },
        )
    )
    world = WorldModel()
    position = iter(range(1, 100))
    journal = Journal(tmp_path, meta={"source": {"kind": "test"}}, position=lambda: next(position))
    run(items, world, [journal])
    assert journal.n_written == 11 and journal.n_verifications == 1
    assert stored_meta(tmp_path) == {"source": {"kind": "test"}}
    assert resume_position(tmp_path) == 11
    again = WorldModel()
    stats = run(journal_inputs(tmp_path), again, [])
    assert stats.skipped == 0
    assert again.objects_document() == world.objects_document()
    assert again.tracks_document() == world.tracks_document()
    (record,) = verification_records(tmp_path)
    assert record["track_id"] == "verified_victim/1" and record["origin"] == "op"
    db = sqlite3.connect(tmp_path / "journal.sqlite")
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_a_replayed_journal_is_not_journaled_twice(tmp_path):
    run(_stream(4), WorldModel(), [Journal(tmp_path)])
    run(journal_inputs(tmp_path), WorldModel(), [Journal(tmp_path)])
    assert len(list(journal_inputs(tmp_path))) == 4


def test_a_file_that_is_not_a_journal_is_a_named_error(tmp_path):
    with pytest.raises(JournalError, match="no journal.sqlite"):
        stored_meta(tmp_path)
    (tmp_path / "journal.sqlite").write_text("not a database at all, just some text here")
    with pytest.raises(JournalError, match="not a victimfusion journal"):
        list(journal_inputs(tmp_path))


CHILD = r"""
import json, sys
from victimfusion.runtime import Input, run
from victimfusion.runtime.journal import Journal
from victimfusion.runtime.merge import OperatorInbox, with_operator
from victimfusion.world import WorldModel
sys.path.insert(0, sys.argv[2])
from tests.helpers import batch
import threading
inbox = OperatorInbox()
items = [Input(f"s:{i}", message=batch(i * 0.5, "face", [((2.0, 0.0, 0.3), 0.1)]))
         for i in range(20)]
def operator():
    f = inbox.submit({"stamp": 5.0, "verification": {"action": "add",
        "type": "verified_victim", "position": [4.0, 1.0, 0.3], "radius": 0.3}})
    print(json.dumps({"id": f.result().track_id}), flush=True)
threading.Thread(target=operator).start()
# the inbox is never closed: the process waits until it is killed
run(with_operator(items, inbox), WorldModel(),
    [Journal(sys.argv[1], commit_every=10**9, commit_seconds=1e9), inbox.replies])
"""


def test_a_verification_survives_sigkill_right_after_its_answer(tmp_path):
    root = str(Path(__file__).resolve().parents[2])
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(tmp_path), root],
        stdout=subprocess.PIPE,
        text=True,
        env={"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"},
    )
    line = proc.stdout.readline()
    proc.kill()  # SIGKILL: no clean-up, no flush, no finish()
    proc.wait(10)
    assert json.loads(line) == {"id": "verified_victim/1"}
    world = WorldModel()
    run(journal_inputs(tmp_path), world, [])
    assert any(t.id == "verified_victim/1" for t in world.tracks())


def test_a_snapshot_and_the_entries_after_it_give_the_state_of_a_full_replay(tmp_path):
    from victimfusion.config import load_config
    from victimfusion.console.state import ConsoleState
    from victimfusion.runtime.journal import Snapshots, latest_snapshot, restore_world

    items = _stream(23)
    items.insert(
        9,
        Input(
            "op",
            message={
                "stamp": 4.0,
                "verification": {
                    "action": "add",
                    "type": "verified_victim",
                    "position": [3.0, 1.0, 0.3],
                    "radius": 0.3,
                },
            },
        ),
    )
    world = WorldModel()
    state = ConsoleState(load_config())
    journal = Journal(tmp_path)
    snapshots = Snapshots(journal, every=5, extra=state.save, every_seconds=None, at_stop=False)
    run(items, world, [journal, state, snapshots])
    assert snapshots.n_written == 4
    seq, saved, extra = latest_snapshot(tmp_path)
    assert seq == 20
    # restore and replay only what follows the snapshot
    resumed, resumed_state = WorldModel(), ConsoleState(load_config())
    restore_world(resumed, saved)
    resumed_state.load(extra)
    rest = list(journal_inputs(tmp_path, after=seq))
    assert len(rest) == 4
    run(rest, resumed, [resumed_state])
    assert resumed.objects_document() == world.objects_document()
    assert resumed.tracks_document() == world.tracks_document()
    assert resumed_state.sightings.last == state.sightings.last
    assert resumed_state.coverage == state.coverage
    db = sqlite3.connect(tmp_path / "journal.sqlite")
    assert db.execute("SELECT count(*) FROM state_snapshots").fetchone()[0] == 2  # the oldest go


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(min_value=0, max_value=15),
    submits=st.lists(st.integers(min_value=0, max_value=15), max_size=6),
)
def test_with_operator_keeps_the_source_order_and_yields_each_message_once(n, submits):
    """Operator messages come out exactly once, before the next input of the source."""
    inbox = OperatorInbox()
    source_items = [Input(f"s:{i}", message={"i": i}) for i in range(n)]

    def source():
        for i, item in enumerate(source_items):
            for k, at in enumerate(submits):
                if at == i:
                    inbox.submit({"k": k})
            yield item
        for k, at in enumerate(submits):
            if at >= n:
                inbox.submit({"k": k})
        inbox.close()

    out = list(with_operator(source(), inbox, poll_seconds=0.001))
    assert [i for i in out if i.where.startswith("s:")] == source_items
    ops = [i for i in out if i.where.startswith("operator#")]
    assert sorted(i.message["k"] for i in ops) == list(range(len(submits)))
    for item in ops:  # submitted while input `at` was pulled: out before input at + 1
        at = submits[item.message["k"]]
        if at + 1 < n:
            assert out.index(item) < out.index(source_items[at + 1])
