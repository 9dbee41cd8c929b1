"""Journal faults (issue 26.4): damage and kills, then the documented resume.

A journal of a console run (12 batches, one operator decision at entry 4, state
snapshots, the meta a ``console`` run stores) is damaged at random: bytes flipped at
random offsets of ``journal.sqlite``, the file truncated, a journaled message that
is not JSON or not an object, an entry missing, a meta value of a wrong type
(``config`` a list, ``source`` a string, ...), a run killed before its clean stop
copied without its ``-wal`` file. Then it is resumed as the documentation says:
``check_journal`` (the check every resume makes), on a damaged entry
``keep_good_entries`` (``--resume-to-last-good``), the run's config, the
``usable_snapshot`` and ``journal_inputs`` replayed into a world model; and every
tenth case the command line (``console --resume``, ``export``,
``--resume-to-last-good``'s step) through typer's runner.

Outcomes: ``rejected`` a named ``JournalError`` naming the file (or a warning said),
``accepted`` a journal that reads as the original did; a crash is any other
exception, a silent acceptance damage resumed from without a word, a loss the
acknowledged decision missing after the recovery although its entry still reads,
a hang a case that took more than 20 s.
"""

from __future__ import annotations

import json
import random
import re
import shutil
import sqlite3
import time
from pathlib import Path
from typing import Any

import pytest
import typer
from typer.testing import CliRunner

from tests.console.test_journal_durability import _damage, _line, _rows
from tests.fuzz.conftest import cases
from tests.helpers import batch
from victimfusion.cli import app
from victimfusion.cli.common import keep_good_journal
from victimfusion.errors import ConfigError
from victimfusion.runtime.journal import (
    _META_TYPES,
    JOURNAL_FILE,
    RUNNING_FILE,
    WAL_FILE,
    DamagedJournalError,
    Journal,
    JournalError,
    Snapshots,
    check_journal,
    journal_inputs,
    keep_good_entries,
    restore_world,
    stored_meta,
    usable_snapshot,
)
from victimfusion.runtime.loop import Input, run
from victimfusion.runtime.pipeline import run_config
from victimfusion.world import WorldModel

DECISION = {"stamp": 2.0, "verification": {
    "action": "add", "type": "verified_victim", "position": [3.0, 1.0, 0.3], "radius": 0.3}}
DECISION_SEQ = 4
ENTRIES = 13
HANG_S = 20.0


def _items(stream: Path) -> list[Input]:
    lines = stream.read_text().splitlines()
    items = [Input(f"{stream}:{i + 1}", message=json.loads(line)) for i, line in enumerate(lines)]
    items.insert(DECISION_SEQ - 1, Input("operator#1", message=DECISION))
    return items


def _clean(folder: Path, stream: Path) -> None:
    """A cleanly stopped console journal of ``stream`` with snapshots every 5 entries."""
    world = WorldModel()
    meta = {"source": {"kind": "jsonl", "path": str(stream)}, "rate": None,
            "config": world.config.model_dump(mode="json")}
    journal = Journal(folder, meta=meta, position=iter(range(1, 100)).__next__)
    run(_items(stream), world, [journal, Snapshots(journal, every=5, every_seconds=None)])


def _killed(folder: Path, copy_full: Path, copy_without_wal: Path, stream: Path) -> None:
    """A run whose process is gone before its clean stop (its entries in the WAL), copied
    with and without ``journal.sqlite-wal``."""
    world = WorldModel()
    journal = Journal(folder, meta={"source": {"kind": "jsonl", "path": str(stream)},
                                    "rate": None, "config": world.config.model_dump(mode="json")})
    journal.start(world)
    for item in _items(stream)[:6]:
        journal.update(item, world.handle(item.message))
    journal._commit()
    for copy, names in ((copy_full, (JOURNAL_FILE, RUNNING_FILE, WAL_FILE)),
                        (copy_without_wal, (JOURNAL_FILE, RUNNING_FILE))):
        copy.mkdir()
        for name in names:
            shutil.copy(folder / name, copy / name)
    journal.finish(world, None)


@pytest.fixture(scope="module")
def templates(tmp_path_factory) -> dict[str, Any]:
    base = tmp_path_factory.mktemp("journal-templates")
    stream = base / "s.jsonl"
    stream.write_text("".join(_line(i) for i in range(12)))
    _clean(base / "clean", stream)
    _killed(base / "killed", base / "killed-copy", base / "killed-no-wal", stream)
    assert _rows(base / "clean") == ENTRIES and _rows(base / "killed-copy") == 6
    assert (base / "killed-no-wal" / WAL_FILE).exists() is False
    messages = [i.message for i in journal_inputs(base / "clean")]
    found = usable_snapshot(base / "clean")
    assert found is not None
    return {"base": base, "messages": messages, "meta": stored_meta(base / "clean"),
            "snapshot": found[0],
            "killed_messages": [i.message for i in journal_inputs(base / "killed-copy")]}


# ----------------------------------------------------------------------------- the damage
WRONG_META = [[1, 2], "scenario", 3, 2.5, True, {"kind": 1}, None, "", [], {}]


def _flip(path: Path, rng: random.Random) -> str:
    data = bytearray(path.read_bytes())
    n = rng.randint(1, 16)
    for _ in range(n):
        data[rng.randrange(len(data))] ^= rng.randint(1, 255)
    path.write_bytes(bytes(data))
    return f"{n} bytes flipped"


def _sql(path: Path, statement: str, *args: Any) -> None:
    db = sqlite3.connect(path)
    db.execute(statement, args)
    db.commit()
    db.close()


def _damaged(rng: random.Random, templates: dict[str, Any], folder: Path) -> str:
    """Copy a template into ``folder`` and damage it; what was done."""
    roll = rng.random()
    source = "killed-no-wal" if roll >= 0.93 else "killed-copy" if roll >= 0.9 else "clean"
    shutil.copytree(templates["base"] / source, folder)
    path = folder / JOURNAL_FILE
    seq = rng.randint(1, ENTRIES)
    if roll < 0.45:
        return _flip(path, rng)
    if roll < 0.6:
        size = path.stat().st_size
        cut = rng.randrange(size)
        with path.open("r+b") as f:
            f.truncate(cut)
        return f"truncated to {cut} of {size} bytes"
    if roll < 0.68:
        text = rng.choice(["not json {", "", "[1, 2]", "null", "1", '"x"', "{", "\x00"])
        _sql(path, "UPDATE inputs SET message = ?, crc = NULL WHERE seq = ?", text, seq)
        return f"entry {seq} message = {text!r}"
    if roll < 0.72:
        _sql(path, "UPDATE inputs SET message = ? WHERE seq = ?",
             json.dumps(batch(99.0, "face", [((9.0, 9.0, 0.3), 0.1)])), seq)
        return f"entry {seq} another message under the old CRC"
    if roll < 0.76:
        _sql(path, "DELETE FROM inputs WHERE seq = ?", seq)
        return f"entry {seq} missing"
    if roll < 0.8:
        how = rng.choice(["flipped bytes", "not JSON", "not an object", "missing entry",
                          "config a list", "source a string"])
        _damage(folder, how)  # (the durability tests' damage of entry 6 / the meta)
        return f"durability damage: {how}"
    if roll < 0.9:
        key = rng.choice(list(_META_TYPES))
        value = rng.choice([v for v in WRONG_META
                            if not isinstance(v, _META_TYPES[key][0])] or [[1]])
        _sql(path, "INSERT OR REPLACE INTO meta (key, value) VALUES (?, ?)", key,
             json.dumps(value))
        return f"meta {key} = {value!r}"
    if source == "killed-copy":
        return "killed, copied with its WAL"
    return "killed, copied without its WAL"


# ----------------------------------------------------------------------------- the resume
def _named(exc: Exception, folder: Path) -> bool:
    return str(folder) in str(exc)


def _decision_reads(backup: Path) -> bool:
    """The acknowledged decision's entry still reads in the damaged journal."""
    try:
        db = sqlite3.connect(f"file:{backup}?mode=ro", uri=True)
        try:
            rows = db.execute("SELECT message FROM inputs WHERE kind != 'batch'").fetchall()
        finally:
            db.close()
    except sqlite3.DatabaseError:
        return False
    return any(r[0] == json.dumps(DECISION) or _loads(r[0]) == DECISION for r in rows)


def _loads(text: Any) -> Any:
    try:
        return json.loads(text)
    except (TypeError, ValueError):
        return None


def _replayed(folder: Path) -> tuple[WorldModel, list[dict]]:
    """The resume's replay: the run's config, its usable snapshot, the entries after it."""
    said: list[str] = []
    config = run_config(folder)
    world = WorldModel(config)
    found = usable_snapshot(folder, report=said.append, config=config)
    after = 0
    if found is not None:
        after = found[0]
        restore_world(world, found[1])
    run(journal_inputs(folder, after=after), world, [])
    return world, said


def _has_decision(world: WorldModel) -> bool:
    return any(t.id == "verified_victim/1" for t in world.tracks())


def _resume(folder: Path, templates: dict[str, Any], what: str) -> tuple[str, str]:
    """(outcome, why) of the documented resume of a damaged run folder."""
    said: list[str] = []
    try:
        n = check_journal(folder, report=said.append)
    except DamagedJournalError as exc:
        if not _named(exc, folder) or "--resume-to-last-good" not in str(exc) and exc.last_good:
            return "silent_acceptances", f"unnamed: {exc}"
        return _recover(folder, exc)
    except JournalError as exc:
        return ("rejected", "") if _named(exc, folder) else ("silent_acceptances", f"{exc}")
    try:
        meta = stored_meta(folder)
        world, snapshot_said = _replayed(folder)
    except (JournalError, ConfigError) as exc:  # e.g. a config mapping that is not valid
        return ("rejected", "") if _named(exc, folder) or "config" in str(exc) else (
            "silent_acceptances", f"{exc}")
    messages = [i.message for i in journal_inputs(folder)]
    killed = "killed" in what
    expected = templates["killed_messages"] if "with its WAL" in what else templates["messages"]
    if said or snapshot_said:
        return "rejected", "warned"  # a warning was said (and the run goes on)
    if what == f"entry {ENTRIES} missing" and messages == expected[:-1]:
        # a journal's last entry gone reads as a run stopped one entry earlier (nothing
        # marks the end): the resume asks the source for that batch again
        return "accepted", ""
    if messages != expected or (not killed and meta != templates["meta"]):
        differs = [i for i, (a, b) in enumerate(zip(messages, expected, strict=False)) if a != b]
        changed = [k for k in meta if meta[k] != templates["meta"].get(k)]
        return "silent_acceptances", (f"{n} entries read, no word (entries {differs} differ, "
                                      f"meta {changed} differs)")
    if not killed and not _has_decision(world):
        return "losses", "the journal reads but the replay lost the decision"
    return "accepted", ""


def _recover(folder: Path, damage: DamagedJournalError) -> tuple[str, str]:
    """``--resume-to-last-good``: keep the good entries; the decision must survive when its
    entry still reads."""
    try:
        kept, _, backup = keep_good_entries(folder)
    except JournalError as exc:  # a damaged meta too: nothing to resume from, named
        return ("rejected", "") if _named(exc, folder) else ("silent_acceptances", f"{exc}")
    assert backup is not None, "a damaged journal was left as it was"
    if check_journal(folder) != kept:
        return "losses", f"kept {kept}, but the journal then holds another count"
    try:
        world, _ = _replayed(folder)
    except (JournalError, ConfigError) as exc:
        return ("rejected", "") if _named(exc, folder) or "config" in str(exc) else (
            "silent_acceptances", f"after the recovery: {exc}")
    if not _has_decision(world) and (damage.last_good >= DECISION_SEQ or _decision_reads(backup)):
        return "losses", f"the decision is gone after keeping {kept} (last good {damage.last_good})"
    return "rejected", ""


def _cli(folder: Path) -> str | None:
    """The command line on a folder the library refused: exit 2, a message naming the
    folder, never a traceback. None when it answered so."""
    runner = CliRunner()
    for args in (["console", "--resume", str(folder), "--port", "0"], ["export", str(folder)]):
        result = runner.invoke(app, args)
        if result.exception is not None and not isinstance(result.exception, SystemExit):
            return f"{args[0]}: {result.exception!r}"
        if result.exit_code != 2 or str(folder) not in result.output.replace("\n", ""):
            return f"{args[0]}: exit {result.exit_code}: {result.output[-200:]}"
    try:
        keep_good_journal(folder, True)
    except typer.Exit:
        pass
    except Exception as exc:  # noqa: BLE001 - a crash
        return f"--resume-to-last-good: {exc!r}"
    return None


def _case(n: int, rng: random.Random, templates: dict[str, Any], folder: Path
          ) -> tuple[str, str, str]:
    """(outcome, why, what was done) of case ``n``."""
    what = _damaged(rng, templates, folder)
    try:
        outcome, why = _resume(folder, templates, what)
        if (outcome, why) == ("rejected", "") and n % 10 == 0:
            # the same damage again, to the command line (when it is an error, not a
            # warning: a warned resume goes on serving)
            shutil.rmtree(folder)
            _damaged(random.Random(n), templates, folder)
            if _resume(folder, templates, what) == ("rejected", ""):
                shutil.rmtree(folder)
                what = _damaged(random.Random(n), templates, folder) + " (and the cli)"
                problem = _cli(folder)
                if problem:
                    outcome, why = "crashes", problem
    except Exception as exc:  # noqa: BLE001 - any other exception is a crash
        outcome, why = "crashes", repr(exc)
    return outcome, why, what


def test_damaged_and_killed_journals_resume_as_documented(tally, templates, tmp_path):
    rng = random.Random(264)
    for n in range(cases(120, 10_000)):
        folder = tmp_path / f"c{n}"
        before = time.monotonic()
        outcome, why, what = _case(n, rng, templates, folder)
        if time.monotonic() - before > HANG_S:
            outcome, why = "hangs", f"{time.monotonic() - before:.0f} s"
        tally.add(outcome, f"{what}: {why}")
        shutil.rmtree(folder, ignore_errors=True)
    tally.check()


# ----------------------------------------------------------------------------- what it found
def test_a_changed_meta_value_is_named_by_its_crc(tmp_path):
    """A flipped byte in the stored config that still reads as JSON changed the config
    the resume ran with, without a word; each meta value now has its CRC."""
    stream = tmp_path / "s.jsonl"
    stream.write_text("".join(_line(i) for i in range(12)))
    _clean(tmp_path / "run", stream)
    path = tmp_path / "run" / JOURNAL_FILE
    db = sqlite3.connect(path)
    (text,) = db.execute("SELECT value FROM meta WHERE key = 'config'").fetchone()
    assert '"new_track_score": 1.5' in text
    db.execute("UPDATE meta SET value = ? WHERE key = 'config'",
               (text.replace('"new_track_score": 1.5', '"new_track_score": 1.7', 1),))
    db.commit()
    with pytest.raises(JournalError, match=r"meta 'config' is damaged \(its CRC"):
        check_journal(path.parent)
    db.execute("DELETE FROM meta WHERE key LIKE 'crc:%'")  # a journal from before the CRCs
    db.commit()
    db.close()
    assert check_journal(path.parent) == ENTRIES
    assert "crc:config" not in stored_meta(path.parent)


def test_a_snapshot_archive_that_fails_its_crc_is_not_used(tmp_path):
    """A flipped byte in a snapshot's arrays archive crashed the resume (BadZipFile)."""
    stream = tmp_path / "s.jsonl"
    stream.write_text("".join(_line(i) for i in range(12)))
    _clean(tmp_path / "run", stream)
    db = sqlite3.connect(tmp_path / "run" / JOURNAL_FILE)
    seq, arrays = db.execute(
        "SELECT seq, arrays FROM state_snapshots ORDER BY seq DESC LIMIT 1").fetchone()
    data = bytearray(arrays)
    data[60] ^= 0x10  # inside the first array member: its CRC-32 no longer matches
    db.execute("UPDATE state_snapshots SET arrays = ? WHERE seq = ?", (bytes(data), seq))
    db.commit()
    db.close()
    said: list[str] = []
    assert usable_snapshot(tmp_path / "run", report=said.append) is None
    assert said and "SnapshotError" in said[0] and "replaying the whole journal" in said[0]
    world, _ = _replayed(tmp_path / "run")  # the resume replays the journal instead
    assert _has_decision(world)


def test_a_flipped_byte_in_the_schema_text_is_a_named_error(tmp_path):
    """Text in SQLite's schema that is not UTF-8 raised UnicodeDecodeError, not a
    DatabaseError, and crashed the resume."""
    stream = tmp_path / "s.jsonl"
    stream.write_text("".join(_line(i) for i in range(12)))
    _clean(tmp_path / "run", stream)
    path = tmp_path / "run" / JOURNAL_FILE
    data = bytearray(path.read_bytes())
    at = data.index(b"CREATE TABLE meta")
    data[at + 7] = 0x9F  # "CREATE \\x9fABLE meta"
    path.write_bytes(bytes(data))
    with pytest.raises(JournalError, match=re.escape(str(path))):
        check_journal(path.parent)
    result = CliRunner().invoke(app, ["export", str(path.parent)])
    assert result.exit_code == 2 and not isinstance(result.exception, UnicodeDecodeError)


def test_export_of_a_damaged_journal_with_a_snapshot_after_the_damage_is_refused(tmp_path):
    """The export started from the latest snapshot and never read the damaged entry:
    exit 0 without a word on a journal every resume refuses."""
    stream = tmp_path / "s.jsonl"
    stream.write_text("".join(_line(i) for i in range(12)))
    _clean(tmp_path / "run", stream)
    _damage(tmp_path / "run", "not JSON")  # entry 6; the snapshots are at 10 and 13
    result = CliRunner().invoke(app, ["export", str(tmp_path / "run")])
    assert result.exit_code == 2, result.output
    assert "entry 6 is damaged" in result.output.replace("\n", "")
