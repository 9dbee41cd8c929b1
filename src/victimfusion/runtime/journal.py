"""The journal: every input the world model accepted, in SQLite, so a restart loses nothing.

:class:`Journal` is a sink. It appends each accepted message (FeatureBatch or
Verification) to ``journal.sqlite`` in the run folder, in the order the loop
handled it, with where it came from and how far the source had got. Because
the world model is deterministic (DESIGN.md: no clock, seeded randomness),
replaying the journal (:func:`journal_inputs`) rebuilds the state it had,
object ids included, and the source can go on after the inputs it had given
(:func:`resume_position`).

Durability (``docs/reference/journal.md``): the database is in WAL mode.
Batches are committed in groups (``synchronous=NORMAL``: a killed process loses
nothing committed, a power cut may lose the last group, which the source gives
again on a restart); a group is committed at most ``commit_seconds`` (0.5 s)
after its first batch, also when nothing follows. A Verification is committed
on its own with ``synchronous=FULL``, which syncs the write-ahead log to disk
before the loop tells the operator it was taken: a verified victim is never
lost (thesis 4.6). A clean stop folds the write-ahead log into the journal
(a checkpoint); ``journal.sqlite-running`` marks a run that has not stopped
cleanly, so a resume warns when its write-ahead log is missing.

Damage: every entry carries the CRC-32 of its message; :func:`check_journal`
(run before every resume) names the first entry that does not read (a changed
checksum, a message that is not a JSON object, a missing entry, a page SQLite
cannot read) with the last good one (:class:`DamagedJournalError`), and
:func:`keep_good_entries` (``--resume-to-last-good``) keeps the good entries
and every later decision that still reads. :func:`stored_meta` names a meta key
of the wrong type.

Snapshots: replaying an hour-long mission takes minutes (``benchmarks/
bench_console.py``), so :class:`Snapshots` (a sink after the others) stores the
world model's state (and, through ``extra``, the console's) every few thousand
messages; a restart loads the latest and replays only the inputs after it.
The world model's part is its explicit, versioned state
(:meth:`WorldModel.state() <victimfusion.world.WorldModel.state>`,
:mod:`victimfusion.world_state`), never its private attributes.
A snapshot is a JSON document and a NumPy ``.npz`` archive (:mod:`.statecodec`):
loading one runs no code it names, so a run folder from someone else is safe to
resume. A snapshot that does not load (damaged, foreign, another version) is a
:class:`SnapshotError`; the console then replays the whole journal instead.
(Older journals' pickled snapshots, in the table ``snapshots``, are never read.)
"""

from __future__ import annotations

import json
import sqlite3
import threading
import time
import zlib
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from ..errors import VictimFusionError
from ..messages import message_to_dict
from ..world import Update, WorldModel
from ..world_state import SCHEMA as WORLD_STATE_SCHEMA
from ..world_state import VERSION as WORLD_STATE_VERSION
from ..world_state import WorldStateError
from .loop import Input, RunStats, Sink
from .statecodec import StateCodecError, decode_state, encode_state

__all__ = [
    "DamagedJournalError",
    "JOURNAL_FILE",
    "JOURNAL_WHERE",
    "Journal",
    "JournalError",
    "RunJournal",
    "check_journal",
    "keep_good_entries",
    "SnapshotError",
    "Snapshots",
    "journal_inputs",
    "latest_snapshot",
    "stored_meta",
    "restore_world",
    "resume_position",
    "usable_snapshot",
    "verification_records",
]

#: The journal's file name in a run folder.
JOURNAL_FILE = "journal.sqlite"
#: The write-ahead log beside it: the last groups until a checkpoint folds them in.
WAL_FILE = JOURNAL_FILE + "-wal"
#: Beside the journal while a run writes it; removed at a clean stop, after the
#: checkpoint that folds the write-ahead log into the journal.
RUNNING_FILE = JOURNAL_FILE + "-running"
#: ``where`` of a replayed journal entry: ``journal#12`` (the journal does not record it again).
JOURNAL_WHERE = "journal#"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS state_snapshots (
    seq INTEGER PRIMARY KEY,
    wall_time REAL NOT NULL,
    document BLOB NOT NULL,
    arrays BLOB
);
CREATE TABLE IF NOT EXISTS inputs (
    seq INTEGER PRIMARY KEY,
    kind TEXT NOT NULL,
    stamp REAL,
    source_position INTEGER,
    origin TEXT NOT NULL,
    wall_time REAL NOT NULL,
    message TEXT NOT NULL,
    result TEXT,
    crc INTEGER
);
"""


class JournalError(VictimFusionError):
    """A journal that cannot be opened or read (missing, not a journal, corrupt)."""


class SnapshotError(JournalError):
    """A snapshot that cannot be loaded (damaged, foreign, of another version)."""


class DamagedJournalError(JournalError):
    """A journal whose entries stop being readable at one entry.

    Attributes:
        path: The journal file.
        bad_entry: The first entry that is damaged or missing.
        last_good: The last entry before it that reads (0: none); a resume can go on from
            it (:func:`keep_good_entries`, ``--resume-to-last-good``).
    """

    def __init__(self, path: Path, bad_entry: int, last_good: int, why: str) -> None:
        self.path, self.bad_entry, self.last_good = path, bad_entry, last_good
        good = (f"entries 1-{last_good} are good: resume from the last good entry with "
                "--resume-to-last-good (the damaged journal is kept beside it), or restore "
                "the run folder from a copy" if last_good else
                "no entry before it is good; restore the run folder from a copy")
        super().__init__(f"{path}: entry {bad_entry} is damaged ({why}); {good}")


#: What SQLite raises for a file it cannot read: a damaged page, or damaged text in the
#: schema (UnicodeDecodeError, not a DatabaseError).
_UNREADABLE = (sqlite3.DatabaseError, UnicodeDecodeError)


def _crc(text: str) -> int:
    return zlib.crc32(text.encode("utf-8"))


def _connect(path: Path) -> sqlite3.Connection:
    try:
        db = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
        db.execute("PRAGMA journal_mode=WAL")
        db.executescript(_SCHEMA)
        columns = {row[1] for row in db.execute("PRAGMA table_info(inputs)")}
        if "crc" not in columns:  # a journal of before the checksums: new entries get one
            db.execute("ALTER TABLE inputs ADD COLUMN crc INTEGER")
    except _UNREADABLE as exc:
        raise JournalError(f"{path}: not a victimfusion journal: {exc}") from None
    return db


def _has_crc(db: sqlite3.Connection) -> bool:
    """Whether the entries have checksums (a damaged schema reads as none: the entries'
    own reading then names the damage)."""
    try:
        return any(row[1] == "crc" for row in db.execute("PRAGMA table_info(inputs)"))
    except _UNREADABLE:
        return False


def _open_existing(run_dir: str | Path) -> tuple[Path, sqlite3.Connection]:
    path = Path(run_dir) / JOURNAL_FILE
    if not path.is_file():
        raise JournalError(f"{run_dir}: no {JOURNAL_FILE}; is this the folder of a console run?")
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        db.execute("SELECT count(*) FROM inputs").fetchone()
    except _UNREADABLE as exc:
        raise JournalError(f"{path}: not a victimfusion journal: {exc}") from None
    return path, db


def stored_meta(run_dir: str | Path) -> dict[str, Any]:
    """The ``meta`` document the run was started with (source, rate, config, ...), as
    stored; :func:`victimfusion.runtime.pipeline.read_meta` reads it in its one shape.

    Raises:
        JournalError: no journal, or not one.
    """
    path, db = _open_existing(run_dir)
    try:
        texts = dict(db.execute("SELECT key, value FROM meta").fetchall())
        meta = {k: json.loads(v) for k, v in texts.items() if not k.startswith(_META_CRC)}
    except (*_UNREADABLE, json.JSONDecodeError, TypeError) as exc:
        raise JournalError(f"{path}: meta cannot be read ({type(exc).__name__}: {exc}); "
                           "the run cannot be resumed from it") from None
    finally:
        db.close()
    for key, value in meta.items():
        accepted = _META_TYPES.get(key)
        if accepted is not None and not isinstance(value, accepted[0]):
            shown = json.dumps(value)[:60]
            raise JournalError(
                f"{path}: meta {key!r} = {shown}: a {type(value).__name__}, expected "
                f"{accepted[1]}; the journal is damaged or not victimfusion's"
            )
    for key, text in texts.items():  # (a journal written before the CRCs has none)
        crc = texts.get(_META_CRC + key)
        if crc is not None and not key.startswith(_META_CRC) and str(_crc(text)) != crc:
            raise JournalError(
                f"{path}: meta {key!r} is damaged (its CRC does not match); the run cannot "
                "be resumed from it: restore the run folder from a copy"
            )
    return meta


#: The meta key prefix of a meta value's CRC (``crc:config``), written beside it.
_META_CRC = "crc:"


def _insert_meta(db: sqlite3.Connection, key: str, value: Any, verb: str = "INSERT") -> None:
    """Store a meta value and, when it was stored, its CRC (read by :func:`stored_meta`)."""
    text = json.dumps(value, allow_nan=verb == "INSERT")  # (a new run's meta: never NaN)
    if db.execute(f"{verb} INTO meta (key, value) VALUES (?, ?)", (key, text)).rowcount:
        db.execute(f"{verb} INTO meta (key, value) VALUES (?, ?)",
                   (_META_CRC + key, str(_crc(text))))


#: The types of the meta keys the commands read (None: not stored).
_META_TYPES: dict[str, tuple[tuple[type, ...], str]] = {
    "config": ((dict, type(None)), "a mapping (the run's config) or null"),
    "source": ((dict, type(None)), "a mapping (kind, path or name, ...) or null"),
    "rate": ((int, float, type(None)), "a number or null"),
    "recording": ((str, type(None)), "a path (text) or null"),
    "command": ((str, type(None)), "a command name (text) or null"),
    "user_config": ((str, type(None)), "a path (text) or null"),
}


def resume_position(run_dir: str | Path) -> int:
    """How many inputs of the source the journaled run had taken (0 for none).

    Raises:
        JournalError: no journal, or not one.
    """
    path, db = _open_existing(run_dir)
    try:
        row = db.execute("SELECT max(source_position) FROM inputs").fetchone()
    finally:
        db.close()
    return int(row[0]) if row and row[0] is not None else 0


def verification_records(run_dir: str | Path) -> list[dict[str, Any]]:
    """The journaled verifications: kind, track id, stamp, origin and wall time, in order.

    ``origin`` is where the message came from (``operator#3`` for the console,
    ``run.jsonl:12`` for a stream); ``wall_time`` is when it was journaled (UNIX seconds).

    Raises:
        JournalError: no journal, or not one.
    """
    path, db = _open_existing(run_dir)
    try:
        rows = db.execute(
            "SELECT kind, result, stamp, origin, wall_time FROM inputs "
            "WHERE kind != 'batch' ORDER BY seq"
        ).fetchall()
    except _UNREADABLE as exc:
        raise JournalError(f"{path}: cannot be read: {exc}") from None
    finally:
        db.close()
    keys = ("kind", "track_id", "stamp", "origin", "wall_time")
    return [dict(zip(keys, row, strict=True)) for row in rows]


def journal_inputs(run_dir: str | Path, after: int = 0) -> Iterator[Input]:
    """The journaled messages in their order, as inputs (``where = journal#<seq>``).

    Args:
        run_dir: The run folder.
        after: Only the entries after this sequence number (a snapshot's).

    Raises:
        JournalError: no journal, or not one.
        DamagedJournalError: an entry that does not read (named, with the last good one).
    """
    path, db = _open_existing(run_dir)
    try:
        for seq, message in _entries(path, db, after):
            yield Input(f"{JOURNAL_WHERE}{seq}", message=message)
    finally:
        db.close()


def _entries(path: Path, db: sqlite3.Connection, after: int = 0,
             last: int | None = None) -> Iterator[tuple[int, dict[str, Any]]]:
    """(seq, message) of the entries after ``after``, each checked: the sequence has no
    gap, the checksum (journals since the checksums) matches, the message is a JSON object.

    Raises:
        DamagedJournalError: at the first entry that is not so.
    """
    crc = ", crc" if _has_crc(db) else ", NULL"
    where = "seq > ?" + ("" if last is None else " AND seq <= ?")
    args = (after,) if last is None else (after, last)
    expected = after + 1
    previous = after
    try:
        cursor = db.execute(
            f"SELECT seq, message{crc} FROM inputs WHERE {where} ORDER BY seq", args)
        for seq, text, check in cursor:
            if seq != expected:
                raise DamagedJournalError(path, expected, previous,
                                          f"entries {expected}-{seq - 1} are missing")
            why = None
            if not isinstance(text, str):
                why = f"the message is a {type(text).__name__}, not text"
            elif check is not None and _crc(text) != check:
                why = "its checksum does not match: the bytes changed after it was written"
            else:
                try:
                    message = json.loads(text)
                except ValueError as exc:
                    message, why = None, f"the message is not JSON: {exc}"
                if why is None and not isinstance(message, dict):
                    why = f"the message is a JSON {type(message).__name__}, not an object"
            if why is not None:
                raise DamagedJournalError(path, seq, previous, why)
            yield seq, message
            previous, expected = seq, seq + 1
    except _UNREADABLE as exc:
        raise DamagedJournalError(path, expected, previous, f"SQLite: {exc}") from None


def check_journal(run_dir: str | Path, report: Callable[[str], None] | None = None) -> int:
    """Read every entry of a journal (as a resume will); the number of entries.

    Also says (through ``report``) when the run did not stop cleanly and its
    write-ahead log is missing (a folder copied without ``journal.sqlite-wal``):
    what the last groups held is then not in the journal.

    Raises:
        JournalError: no journal, not one, or its meta is damaged.
        DamagedJournalError: an entry that does not read (named, with the last good one).
    """
    folder = Path(run_dir)
    if (folder / RUNNING_FILE).exists() and not (folder / WAL_FILE).exists() and report:
        report(
            f"warning: {folder / JOURNAL_FILE}: the run did not stop cleanly, and "
            f"{WAL_FILE} is missing: the entries and decisions after its last checkpoint "
            f"are lost. If the run folder was copied, copy {WAL_FILE} with it"
        )
    stored_meta(run_dir)
    path, db = _open_existing(run_dir)
    try:
        return sum(1 for _ in _entries(path, db))
    finally:
        db.close()


def keep_good_entries(run_dir: str | Path) -> tuple[int, int, Path | None]:
    """Make the run folder's journal its entries up to the last good one, and the
    operator's decisions after it that still read.

    The damaged journal is renamed (``journal.damaged-<time>.sqlite``, with its
    write-ahead log) and a new one gets its meta, the good entries, the snapshots
    among them and then every later verification that reads (a verified victim is
    never dropped; thesis 4.6); the batches after the damage are left out, and the
    source gives them again on the resume. A journal that reads to its end is left
    as it is.

    Returns:
        (entries kept, of them the decisions kept from after the damage, the damaged
        journal's new path or None when nothing was damaged).

    Raises:
        JournalError: no journal, or its meta is damaged (there is nothing to resume from).
    """
    folder = Path(run_dir)
    try:
        return check_journal(folder), 0, None
    except DamagedJournalError as exc:
        last_good = exc.last_good
    meta = stored_meta(folder)
    backup = folder / f"journal.damaged-{time.strftime('%Y%m%dT%H%M%S')}.sqlite"
    for suffix in ("", "-wal", "-shm"):
        old = folder / (JOURNAL_FILE + suffix)
        if old.exists():
            old.rename(backup.with_name(backup.name + suffix))
    src = sqlite3.connect(f"file:{backup}?mode=ro", uri=True)
    new = _connect(folder / JOURNAL_FILE)
    columns = ("kind, stamp, source_position, origin, wall_time, message, result, crc")
    rescued = 0
    try:
        new.execute("BEGIN")
        for key, value in meta.items():
            _insert_meta(new, key, value)
        crc = ", crc" if _has_crc(src) else ", NULL"
        select = ("SELECT seq, kind, stamp, source_position, origin, wall_time, message, "
                  f"result{crc} FROM inputs")
        for row in src.execute(f"{select} WHERE seq <= ? ORDER BY seq", (last_good,)):
            new.execute(f"INSERT INTO inputs (seq, {columns}) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                        (*row[:8], _crc(row[6])))
        try:
            for snap in src.execute("SELECT seq, wall_time, document, arrays FROM "
                                    "state_snapshots WHERE seq <= ?", (last_good,)):
                new.execute("INSERT INTO state_snapshots VALUES (?, ?, ?, ?)", snap)
        except _UNREADABLE:
            pass  # no snapshot is kept: the resume replays the good entries
        for row in _later_decisions(src, select, last_good):
            new.execute(f"INSERT INTO inputs ({columns}) VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                        (row[1], row[2], None, row[4], row[5], row[6], row[7], _crc(row[6])))
            rescued += 1
        new.execute("COMMIT")
        new.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    finally:
        src.close()
        new.close()
    (folder / RUNNING_FILE).unlink(missing_ok=True)
    return last_good + rescued, rescued, backup


def _later_decisions(db: sqlite3.Connection, select: str, after: int) -> list[tuple]:
    """The verification entries after ``after`` that read, each on its own (a damaged
    page hides only what is on it)."""
    try:
        seqs = [r[0] for r in db.execute("SELECT seq FROM inputs WHERE seq > ? AND "
                                         "kind != 'batch' AND kind != 'duplicate'", (after,))]
    except _UNREADABLE:
        return []
    out = []
    for seq in seqs:
        try:
            row = db.execute(f"{select} WHERE seq = ?", (seq,)).fetchone()
        except _UNREADABLE:
            continue
        text, check = row[6], row[8]
        if not isinstance(text, str) or (check is not None and _crc(text) != check):
            continue
        try:
            if isinstance(json.loads(text), dict):
                out.append(row)
        except ValueError:
            continue
    return out


def latest_snapshot(run_dir: str | Path) -> tuple[int, dict[str, Any], Any] | None:
    """The latest snapshot: (last journal entry in it, the world model's state, extra).

    The state is :meth:`WorldModel.state() <victimfusion.world.WorldModel.state>`'s
    plain data (schema ``victimfusion-world``); give it to :func:`restore_world`.

    Returns:
        None when the journal has no snapshot.

    Raises:
        JournalError: no journal, or not one.
        SnapshotError: the snapshot cannot be loaded, or is of another version (the
            journal itself may still replay).
    """
    path, db = _open_existing(run_dir)
    try:
        row = db.execute(
            "SELECT seq, document, arrays FROM state_snapshots ORDER BY seq DESC LIMIT 1"
        ).fetchone()
    except _UNREADABLE as exc:
        if "no such table" in str(exc):  # a journal of before the safe snapshots
            return None
        raise JournalError(f"{path}: cannot be read: {exc}") from None
    finally:
        db.close()
    if row is None:
        return None
    try:
        saved = decode_state(row[1], row[2])
    except StateCodecError as exc:
        raise SnapshotError(f"{path}: snapshot at entry {row[0]} cannot be loaded: {exc}") from None
    world = saved.get("world") if isinstance(saved, dict) else None
    if isinstance(world, WorldModel):  # before the versioned state: private attributes
        raise SnapshotError(
            f"{path}: snapshot at entry {row[0]} is of an older version (a world model "
            f"object, before the {WORLD_STATE_SCHEMA!r} schema); it is not loaded"
        )
    if not isinstance(world, dict) or world.get("schema") != WORLD_STATE_SCHEMA:
        raise SnapshotError(
            f"{path}: snapshot at entry {row[0]} is not a victimfusion world model's state"
        )
    if world.get("version") != WORLD_STATE_VERSION:
        raise SnapshotError(
            f"{path}: snapshot at entry {row[0]} is of {WORLD_STATE_SCHEMA!r} version "
            f"{world.get('version')!r}; this victimfusion reads version {WORLD_STATE_VERSION}"
        )
    return int(row[0]), world, saved.get("extra")


def usable_snapshot(
    run_dir: str | Path, report: Callable[[str], None] | None = None,
    config: Any = None,
) -> tuple[int, dict[str, Any], Any] | None:
    """:func:`latest_snapshot`, or None (replay the whole journal) when it does not load.

    Args:
        run_dir: The run folder.
        report: Gets the :class:`SnapshotError` line when the snapshot is not used.
        config: The config the state will be restored into: the snapshot is tried on a
            world model of it first, so :func:`restore_world` cannot fail later.

    Raises:
        JournalError: no journal, or not one.
    """
    try:
        found = latest_snapshot(run_dir)
        if found is not None and config is not None:
            from ..config import MapConfig

            trial = WorldModel(config.model_copy(update={"map": MapConfig()}))
            restore_world(trial, found[1])
        return found
    except SnapshotError as exc:
        if report is not None:
            report(f"SnapshotError: {exc}; replaying the whole journal instead")
        return None


def restore_world(world: WorldModel, saved: Mapping[str, Any]) -> None:
    """Give ``world`` the state of a snapshot (:func:`latest_snapshot`); it keeps its own
    config and occlusion test.

    Raises:
        SnapshotError: the state does not fit ``world``'s config, or is damaged
            (``world`` is unchanged).
    """
    try:
        world.restore(saved)
    except WorldStateError as exc:
        raise SnapshotError(f"snapshot: {exc}") from None


class Journal(Sink):
    """Records every accepted input in ``<run_dir>/journal.sqlite`` (see the module docstring).

    Durability (``docs/reference/journal.md``): a batch is in a group that is committed
    after ``commit_every`` batches or ``commit_seconds`` after its first batch, whichever
    comes first, also when nothing follows (a thread commits a group that waits); a
    verification is committed (and synced) on its own before the sinks after the journal
    hear of it, so before any reply. At a clean stop a checkpoint folds the write-ahead
    log into the journal file; ``journal.sqlite-running`` marks a run that has not stopped
    cleanly.

    Args:
        run_dir: The run folder (created if missing). An existing journal is
            appended to (a resumed run).
        meta: What the run was started with (JSON-ready), stored once; a
            resumed run keeps the first run's.
        position: Returns the source position of the input being handled
            (:attr:`victimfusion.runtime.merge.MergedSource.position`), or None.
        commit_every: Batches per group commit.
        commit_seconds: Wall-clock seconds after a group's first batch within which it
            is committed.

    Raises:
        JournalError: the file exists but is not a journal.
    """

    def __init__(
        self,
        run_dir: str | Path,
        meta: Mapping[str, Any] | None = None,
        position: Callable[[], int | None] | None = None,
        commit_every: int = 500,
        commit_seconds: float = 0.5,
    ) -> None:
        self.path = Path(run_dir) / JOURNAL_FILE
        self.meta = dict(meta or {})
        self.position = position
        self.commit_every = commit_every
        self.commit_seconds = commit_seconds
        self.before_close: list[Callable[[], None]] = []  # run at finish, before the close
        #: Held around every use of the connection (the loop's thread, the committer).
        self.lock = threading.Condition(threading.RLock())
        self._db: sqlite3.Connection | None = None
        self._committer: threading.Thread | None = None
        self._open_rows = 0
        self._open_since = 0.0
        self.n_written = 0
        self.n_verifications = 0
        self.n_timed_commits = 0
        self.last_seq = 0

    def start(self, world: WorldModel) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        (self.path.parent / RUNNING_FILE).write_text(f"{time.time():.3f}\n")
        db = _connect(self.path)
        db.execute("PRAGMA synchronous=NORMAL")
        for key, value in self.meta.items():
            _insert_meta(db, key, value, "INSERT OR IGNORE")
        row = db.execute("SELECT max(seq) FROM inputs").fetchone()
        self.last_seq = int(row[0] or 0)
        db.execute("PRAGMA wal_checkpoint(TRUNCATE)")  # the tables and meta in the file itself
        self._db = db
        self._committer = threading.Thread(
            target=self._commit_when_due, name="journal-commit", daemon=True)
        self._committer.start()

    def _commit_when_due(self) -> None:
        """Commit a group ``commit_seconds`` after its first batch if nothing else did."""
        with self.lock:
            while self._db is not None:
                if not self._open_rows:
                    self.lock.wait()
                    continue
                left = self._open_since + self.commit_seconds - time.monotonic()
                if left > 0:
                    self.lock.wait(left)
                    continue
                self._commit()
                self.n_timed_commits += 1

    def update(self, item: Input | None, update: Update) -> None:
        if item is None or self._db is None or item.where.startswith(JOURNAL_WHERE):
            return
        message = item.message
        if not isinstance(message, dict):
            message = message_to_dict(message)
        text = json.dumps(message, separators=(",", ":"), allow_nan=False)
        position = self.position() if self.position is not None else None
        if item.where.startswith(("operator#", "team/")):
            position = None  # not an input of the source
        row = (
            update.kind,
            message.get("stamp"),
            position,
            item.where,
            time.time(),
            text,
            update.track_id,
            _crc(text),
        )
        insert = (
            "INSERT INTO inputs (kind, stamp, source_position, origin, wall_time, message, "
            "result, crc) VALUES (?, ?, ?, ?, ?, ?, ?, ?)"
        )
        with self.lock:
            db = self._db
            if update.kind == "batch" or update.kind == "duplicate":
                if self._open_rows == 0:
                    db.execute("BEGIN")
                    self._open_since = time.monotonic()
                    self.lock.notify()
                self.last_seq = int(db.execute(insert, row).lastrowid)
                self._open_rows += 1
                if (
                    self._open_rows >= self.commit_every
                    or time.monotonic() - self._open_since >= self.commit_seconds
                ):
                    self._commit()
            else:  # a verification: on disk (fsync'd) before anyone is told
                self._commit()
                db.execute("PRAGMA synchronous=FULL")
                db.execute("BEGIN")
                self.last_seq = int(db.execute(insert, row).lastrowid)
                db.execute("COMMIT")
                db.execute("PRAGMA synchronous=NORMAL")
                self.n_verifications += 1
            self.n_written += 1

    def _commit(self) -> None:
        with self.lock:
            if self._db is not None and self._open_rows:
                self._db.execute("COMMIT")
                self._open_rows = 0

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        with self.lock:
            if self._db is None:
                return
            self._commit()
            for hook in self.before_close:  # e.g. the last snapshot of a clean stop
                hook()
            db, self._db = self._db, None
            self.lock.notify_all()
            try:  # a clean stop: the write-ahead log folded into the journal file
                db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
            finally:
                db.close()
        if self._committer is not None:
            self._committer.join(timeout=5.0)
        (self.path.parent / RUNNING_FILE).unlink(missing_ok=True)


class Snapshots(Sink):
    """Stores the state after every operator decision, every ``every`` journaled messages or
    ``every_seconds`` of wall-clock time, whichever comes first, and at a clean stop, so a
    restart replays only the rest and shows every decision at once (a restart after a clean
    stop replays nothing).

    Put it after every sink whose state ``extra`` returns (the console's), so a
    snapshot holds what they have after the same message.

    Args:
        journal: The run's journal (its connection and last entry are used).
        every: Journaled messages between snapshots.
        extra: Returns more state to store with the world model (what
            :func:`~.statecodec.encode_state` takes), or None.
        keep: How many snapshots are kept (the oldest are deleted).
        every_seconds: Wall-clock seconds after which a message that changed the state is
            followed by a snapshot (None: by count only).
        at_stop: Also store one when the journal closes (a clean stop), if anything changed
            since the last one.
    """

    def __init__(
        self,
        journal: Journal,
        every: int = 5000,
        extra: Callable[[], Any] | None = None,
        keep: int = 2,
        every_seconds: float | None = 10.0,
        at_stop: bool = True,
    ) -> None:
        self.journal = journal
        self.every = every
        self.extra = extra
        self.keep = keep
        self.every_seconds = every_seconds
        self._world: WorldModel | None = None
        self._since = 0
        self._last = time.monotonic()
        self.n_written = 0
        if at_stop:
            journal.before_close.append(self._at_stop)

    def _at_stop(self) -> None:
        if self._since:
            self.write()

    def start(self, world: WorldModel) -> None:
        self._world = world

    def update(self, item: Input | None, update: Update) -> None:
        if item is None or item.where.startswith(JOURNAL_WHERE):
            return
        self._since += 1
        # an operator decision (the world model fuses after it) is snapshotted at once
        if item.where.startswith("operator#") or self._since >= self.every or (
            self.every_seconds is not None
            and time.monotonic() - self._last >= self.every_seconds
        ):
            self.write()

    def write(self) -> None:
        """Store a snapshot now (after committing the journal)."""
        with self.journal.lock:
            self._write()

    def _write(self) -> None:
        db, world = self.journal._db, self._world
        if db is None or world is None or self.journal.last_seq == 0:
            return
        self.journal._commit()
        extra = None if self.extra is None else self.extra()
        document, arrays = encode_state({"world": world.state(), "extra": extra})
        db.execute("BEGIN")
        db.execute(
            "INSERT OR REPLACE INTO state_snapshots (seq, wall_time, document, arrays) "
            "VALUES (?, ?, ?, ?)",
            (self.journal.last_seq, time.time(), document, arrays),
        )
        db.execute(
            "DELETE FROM state_snapshots WHERE seq NOT IN "
            "(SELECT seq FROM state_snapshots ORDER BY seq DESC LIMIT ?)",
            (self.keep,),
        )
        db.execute("COMMIT")
        self._since = 0
        self._last = time.monotonic()
        self.n_written += 1


class RunJournal:
    """The journal of one run folder, new or resumed: what every door with a journal shares
    (the console's runs, ``node world`` without a console).

    A new run refuses a folder that holds a journal already; a resume needs one, reads
    every entry first (a damaged one is named before anything starts) and takes the
    latest snapshot that loads. Its sinks, in the loop's order: :attr:`restore` (gives
    the world model the snapshot's state at the start), :attr:`journal` (before any
    sink that replies), then :attr:`snapshots` (after the sinks whose state ``extra``
    returns). :meth:`resumed_inputs` are the journal's entries after that snapshot, to
    take before the source's new inputs.

    Args:
        run_dir: The run folder.
        config: The world model's config (a snapshot is tried on it before it is used).
        meta: What the run was started with (stored once; a resume keeps the first run's).
        resume: Go on with the journal in ``run_dir``.
        say: Gets the warnings (a missing write-ahead log, a snapshot not used).
        position: The source position of the input being handled (:class:`Journal`).
        snapshot_every: Journaled messages between snapshots.
        extra: More state for each snapshot (:class:`Snapshots`); ``load_extra`` gets it
            back on a resume.

    Raises:
        JournalError: a resume without a journal, or a new run into a folder with one.
        DamagedJournalError: a resume of a journal with a damaged entry.
    """

    def __init__(
        self,
        run_dir: str | Path,
        config: Any,
        meta: Mapping[str, Any] | None = None,
        resume: bool = False,
        say: Callable[[str], None] | None = None,
        position: Callable[[], int | None] | None = None,
        snapshot_every: int = 5000,
        extra: Callable[[], Any] | None = None,
        load_extra: Callable[[Any], None] | None = None,
    ) -> None:
        self.run_dir = Path(run_dir)
        journal_file = self.run_dir / JOURNAL_FILE
        if resume and not journal_file.is_file():
            raise JournalError(f"{self.run_dir}: no {JOURNAL_FILE} to resume from")
        if not resume and journal_file.exists():
            raise JournalError(
                f"{self.run_dir}: has a journal of another run already; resume it with "
                f"--resume {self.run_dir}, or choose another --out"
            )
        if resume:  # every entry read before anything starts: a damaged one is named now
            check_journal(self.run_dir, report=say)
        self.resume = resume
        self.load_extra = load_extra
        self.journal = Journal(self.run_dir, meta, position=position)
        self.snapshots = Snapshots(self.journal, snapshot_every, extra=extra)
        #: The snapshot a resume starts from: (its last entry, world state, extra), or None.
        self.saved = usable_snapshot(self.run_dir, say, config) if resume else None
        self.restore = _RestoreSnapshot(self)

    @property
    def after(self) -> int:
        """The last journal entry the snapshot holds (0: replay the whole journal)."""
        return self.saved[0] if self.saved is not None else 0

    def resumed_inputs(self) -> Iterator[Input] | tuple[()]:
        """On a resume: the journal's entries after the snapshot; else nothing."""
        return journal_inputs(self.run_dir, after=self.after) if self.resume else ()

    def sinks(self) -> list[Sink]:
        """restore, journal, snapshots: for a run without sinks between them (no console)."""
        return [self.restore, self.journal, self.snapshots]


class _RestoreSnapshot(Sink):
    """On a resume from a snapshot: gives the world model (and ``load_extra``) its state."""

    def __init__(self, owner: RunJournal) -> None:
        self.owner = owner

    def start(self, world: WorldModel) -> None:
        if self.owner.saved is None:
            return
        _, saved_world, extra = self.owner.saved
        restore_world(world, saved_world)
        if extra is not None and self.owner.load_extra is not None:
            self.owner.load_extra(extra)
