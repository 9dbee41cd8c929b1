"""The journal keeps what was acknowledged: timed group commits, decisions before replies,
a checkpoint at clean stops, a warning for a missing write-ahead log, damaged journals named
with their first bad entry and resumable from the last good one (docs/reference/journal.md)."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.console.conftest import SRC
from tests.helpers import batch, wait_until
from victimfusion.runtime.journal import (
    JOURNAL_FILE,
    RUNNING_FILE,
    WAL_FILE,
    DamagedJournalError,
    Journal,
    JournalError,
    check_journal,
    journal_inputs,
    keep_good_entries,
    stored_meta,
    verification_records,
)
from victimfusion.runtime.loop import Input, run
from victimfusion.world import WorldModel

#: VICTIMFUSION_FUZZ_LONG=1: many more damaged journals (the default stays short).
LONG = os.environ.get("VICTIMFUSION_FUZZ_LONG", "") not in ("", "0")


def _rows(run_dir, kind: str | None = None) -> int:
    """Committed journal rows, as another process sees them (0 before the file exists)."""
    path = run_dir / JOURNAL_FILE
    if not path.is_file():
        return 0
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)
    try:
        query = "SELECT count(*) FROM inputs" + ("" if kind is None else " WHERE kind = ?")
        return db.execute(query, () if kind is None else (kind,)).fetchone()[0]
    except sqlite3.OperationalError:  # the tables are not there yet
        return 0
    finally:
        db.close()


def _line(i: int) -> str:
    return json.dumps(batch(0.5 * i, "face", [((2.0, 0.0, 0.3), 0.1)])) + "\n"


def _journal_run(run_dir, n: int = 12, verify_at: int | None = 4) -> WorldModel:
    items = [Input(f"s:{i + 1}", message=batch(0.5 * i, "face", [((2.0, 0.0, 0.3), 0.1)]))
             for i in range(n)]
    if verify_at is not None:
        items.insert(verify_at, Input("operator#1", message={"stamp": 2.0, "verification": {
            "action": "add", "type": "verified_victim", "position": [3.0, 1.0, 0.3],
            "radius": 0.3}}))
    world = WorldModel()
    run(items, world, [Journal(run_dir, meta={"source": {"kind": "jsonl", "path": "x"}})])
    return world


# ------------------------------------------------------------------ commits in bounded time
def test_a_group_is_committed_within_half_a_second_when_nothing_follows(tmp_path):
    lull, done = threading.Event(), threading.Event()

    def source():
        for i in range(10):
            yield Input(f"s:{i + 1}", message=batch(0.5 * i, "face", [((2.0, 0.0, 0.3), 0.1)]))
        lull.set()
        done.wait(30)  # nothing more arrives for a while

    journal = Journal(tmp_path, commit_seconds=0.5)
    loop = threading.Thread(target=run, args=(source(), WorldModel(), [journal]))
    loop.start()
    try:
        wait_until(lull.is_set, 30, "the 10 batches")
        wait_until(lambda: _rows(tmp_path) == 10, 10, "the 10 rows committed in the lull")
        assert journal.n_timed_commits >= 1  # no later batch committed them
    finally:
        done.set()
        loop.join(30)


def test_ten_batches_a_lull_and_sigkill_keep_the_ten(start_console, tmp_path):
    run_dir = tmp_path / "run"
    server = start_console("-", "--rate", "0", "--out", str(run_dir), stdin=True)
    for i in range(10):
        server.proc.stdin.write(_line(i))
    server.proc.stdin.flush()  # and then nothing: the stream stays open
    wait_until(lambda: _rows(run_dir) == 10, 30, "10 journal rows during the lull")
    assert server.proc.poll() is None  # still running, still in the lull: the kill lands here
    server.kill()
    assert server.proc.returncode == -9
    assert _rows(run_dir) == 10
    assert (run_dir / RUNNING_FILE).exists()  # it did not stop cleanly
    assert [m.message["stamp"] for m in journal_inputs(run_dir)] == [0.5 * i for i in range(10)]


def test_a_decision_is_in_the_journal_before_its_reply(start_console, tmp_path):
    run_dir, stream = tmp_path / "run", tmp_path / "s.jsonl"
    # 3 batches, then one 1000 stream seconds later: at real time the source waits for it
    # (a paced source takes the operator's decisions while it waits)
    stream.write_text("".join(_line(i) for i in (0, 1, 2, 2000)))
    server = start_console(str(stream), "--rate", "1", "--out", str(run_dir))
    wait_until(lambda: _rows(run_dir) == 3, 30, "3 journal rows")
    status, body = server.request("POST", "/api/verification", {"verification": {
        "action": "add", "type": "verified_victim", "position": [2.0, 1.0, 0.3],
        "radius": 0.3}})
    assert status == 200, body
    server.kill()  # at once after the reply
    assert server.proc.returncode == -9
    (decision,) = verification_records(run_dir)
    assert decision["track_id"] == body["id"] == "verified_victim/1"


# ------------------------------------------------------------------ clean stops, missing WAL
def test_a_clean_stop_folds_the_write_ahead_log_into_the_journal(start_console, tmp_path):
    run_dir = tmp_path / "run"
    server = start_console("-", "--rate", "0", "--out", str(run_dir), stdin=True)
    for i in range(5):
        server.proc.stdin.write(_line(i))
    server.proc.stdin.close()  # the stream ends
    wait_until(lambda: server.state()["source_done"], 30, "the end of the stream")
    assert server.stop() == 0
    wal = run_dir / WAL_FILE
    assert not wal.exists() or wal.stat().st_size == 0
    assert not (run_dir / RUNNING_FILE).exists()
    alone = tmp_path / "copy"
    alone.mkdir()
    shutil.copy(run_dir / JOURNAL_FILE, alone / JOURNAL_FILE)  # the journal file alone
    assert _rows(alone) == 5


def test_resume_warns_when_the_write_ahead_log_of_an_unclean_stop_is_missing(tmp_path):
    run_dir, copy = tmp_path / "run", tmp_path / "copy"
    journal = Journal(run_dir)
    journal.start(WorldModel())
    _journal_run(tmp_path / "other")  # (another run, cleanly stopped: no warning for it)
    for i in range(4):
        item = Input(f"s:{i + 1}", message=batch(0.5 * i, "face", [((2.0, 0.0, 0.3), 0.1)]))
        journal.update(item, WorldModel().handle(item.message))
    journal._commit()
    # the process is gone without a clean stop; the folder is copied without the WAL
    copy.mkdir()
    for name in (JOURNAL_FILE, RUNNING_FILE):
        shutil.copy(run_dir / name, copy / name)
    said: list[str] = []
    assert check_journal(copy, report=said.append) == 0  # the 4 entries were in the WAL
    assert said and WAL_FILE in said[0] and "did not stop cleanly" in said[0]
    assert check_journal(run_dir) == 4
    said.clear()
    check_journal(tmp_path / "other", report=said.append)
    assert said == []
    journal.finish(WorldModel(), None)


# ------------------------------------------------------------------ damage
def _damage(run_dir, how: str) -> int:
    """Damage entry 6 (or the meta) of a cleanly stopped journal; the entry damaged."""
    path = run_dir / JOURNAL_FILE
    if how == "flipped bytes":
        db = sqlite3.connect(path)
        text = db.execute("SELECT message FROM inputs WHERE seq = 6").fetchone()[0]
        db.close()
        data = bytearray(path.read_bytes())
        at = data.index(text.encode())
        for k in range(16):  # 16 bytes of entry 6's message flipped on disk
            data[at + 20 + 3 * k] ^= 0x5A
        path.write_bytes(bytes(data))
        return 6
    db = sqlite3.connect(path)
    if how == "not JSON":
        db.execute("UPDATE inputs SET message = 'not json {', crc = NULL WHERE seq = 6")
    elif how == "not an object":
        db.execute("UPDATE inputs SET message = '[1, 2]', crc = NULL WHERE seq = 6")
    elif how == "missing entry":
        db.execute("DELETE FROM inputs WHERE seq = 6")
    elif how == "config a list":
        db.execute("UPDATE meta SET value = '[1, 2]' WHERE key = 'source'")
        db.execute("INSERT OR REPLACE INTO meta VALUES ('config', '[1, 2]')")
    elif how == "source a string":
        db.execute("UPDATE meta SET value = '\"scenario\"' WHERE key = 'source'")
    db.commit()
    db.close()
    return 6


@pytest.mark.parametrize("how", ["flipped bytes", "not JSON", "not an object", "missing entry"])
def test_a_damaged_entry_is_named_with_the_last_good_one_and_the_rest_can_resume(tmp_path, how):
    _journal_run(tmp_path, n=12, verify_at=3)
    assert _rows(tmp_path) == 13
    bad = _damage(tmp_path, how)
    with pytest.raises(DamagedJournalError, match=f"entry {bad} is damaged") as caught:
        check_journal(tmp_path)
    assert str(tmp_path / JOURNAL_FILE) in str(caught.value)
    assert caught.value.last_good == bad - 1 and "--resume-to-last-good" in str(caught.value)
    with pytest.raises(DamagedJournalError):
        list(journal_inputs(tmp_path))
    kept, decisions, backup = keep_good_entries(tmp_path)
    assert kept == bad - 1 and decisions == 0 and backup is not None and backup.is_file()
    assert check_journal(tmp_path) == bad - 1
    replayed = WorldModel()
    run(journal_inputs(tmp_path), replayed, [])
    assert any(t.id == "verified_victim/1" for t in replayed.tracks())  # the decision kept
    assert stored_meta(tmp_path)["source"] == {"kind": "jsonl", "path": "x"}


@pytest.mark.parametrize(("how", "match"), [
    ("config a list", r"meta '(config|source)' = \[1, 2\]: a list, expected a mapping"),
    ("source a string", "meta 'source' = \"scenario\": a str, expected a mapping"),
])
def test_a_damaged_meta_is_a_named_journal_error(tmp_path, how, match):
    _journal_run(tmp_path)
    _damage(tmp_path, how)
    with pytest.raises(JournalError, match=match):
        stored_meta(tmp_path)
    with pytest.raises(JournalError, match=match):
        keep_good_entries(tmp_path)  # no resume without the meta


def _cli(*args: str) -> subprocess.CompletedProcess:
    env = {"PYTHONPATH": str(SRC), "PATH": "/usr/bin:/bin"}
    return subprocess.run([sys.executable, "-m", "victimfusion", *args], capture_output=True,
                          text=True, env=env, timeout=120)


# (each kind of damage is tested on the library above; here the command line's answer)
@pytest.mark.parametrize("how", ["flipped bytes", "config a list"])
def test_resume_of_a_damaged_journal_exits_2_naming_the_file_never_a_traceback(tmp_path, how):
    stream = tmp_path / "s.jsonl"
    stream.write_text("".join(_line(i) for i in range(12)))
    run_dir = tmp_path / "run"
    world = WorldModel()
    run([Input(f"{stream}:{i + 1}", message=json.loads(line)) for i, line in
         enumerate(stream.read_text().splitlines())], world,
        [Journal(run_dir, meta={"source": {"kind": "jsonl", "path": str(stream)}, "rate": None,
                                "config": world.config.model_dump(mode="json")},
                 position=iter(range(1, 100)).__next__)])
    _damage(run_dir, how)
    res = _cli("console", "--resume", str(run_dir), "--port", "0")
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr and str(run_dir / JOURNAL_FILE) in res.stderr
    if how == "flipped bytes":
        assert "entry 6 is damaged" in res.stderr and "--resume-to-last-good" in res.stderr
    exported = _cli("export", str(run_dir))  # the export reads the journal too
    assert exported.returncode == 2, exported.stderr
    assert "Traceback" not in exported.stderr and str(run_dir / JOURNAL_FILE) in exported.stderr


def test_resume_to_last_good_goes_on_from_the_last_good_entry(start_console, tmp_path):
    stream = tmp_path / "s.jsonl"
    stream.write_text("".join(_line(i) for i in range(12)))
    run_dir = tmp_path / "run"
    server = start_console(str(stream), "--rate", "0", "--out", str(run_dir))
    wait_until(lambda: server.state()["source_done"], 30, "the end of the stream")
    status, body = server.request("POST", "/api/verification", {"verification": {
        "action": "add", "type": "verified_victim", "position": [2.0, 1.0, 0.3],
        "radius": 0.3}})
    assert status == 200, body
    assert server.stop() == 0
    _damage(run_dir, "not JSON")
    resumed = start_console("--resume", str(run_dir), "--resume-to-last-good", "--rate", "0")
    wait_until(lambda: resumed.state()["source_done"], 30, "the resumed stream's end")
    said = "".join(resumed.stderr)
    assert "6 good entries (1 of them operator decisions from after the damage)" in said
    assert resumed.stop() == 0
    assert check_journal(run_dir) == 13  # 5 kept + the decision + the stream's 7 after them
    assert [r["track_id"] for r in verification_records(run_dir)] == ["verified_victim/1"]
    assert list(run_dir.glob("journal.damaged-*.sqlite"))


_FLIPS = st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(1, 255)),
                  min_size=1, max_size=16)


@settings(max_examples=400 if LONG else 15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(flips=_FLIPS)
def test_flipped_bytes_anywhere_give_a_named_error_or_a_journal_that_reads(tmp_path, flips):
    import tempfile

    run_dir = Path(tempfile.mkdtemp(dir=tmp_path))  # one folder per example
    _journal_run(run_dir, n=12, verify_at=3)
    path = run_dir / JOURNAL_FILE
    data = bytearray(path.read_bytes())
    for where, mask in flips:
        data[int(where * len(data))] ^= mask
    path.write_bytes(bytes(data))
    try:
        n = check_journal(run_dir)
    except JournalError as exc:  # named: the file, and the entry when it is one
        assert str(path) in str(exc) or str(run_dir) in str(exc)
        if isinstance(exc, DamagedJournalError):
            kept, _, backup = keep_good_entries(run_dir)
            assert kept >= exc.last_good and backup is not None
            assert check_journal(run_dir) == kept
    else:  # the flips hit no entry: every entry reads as a message
        assert all(isinstance(i.message, dict) for i in journal_inputs(run_dir))
        assert n == 13  # nothing lost without a word
