"""The journal: every input the world model accepted, in SQLite, so a restart loses nothing.

:class:`Journal` is a sink. It appends each accepted message (FeatureBatch or
Verification) to ``journal.sqlite`` in the run folder, in the order the loop
handled it, with where it came from and how far the source had got. Because
the world model is deterministic (DESIGN.md: no clock, seeded randomness),
replaying the journal (:func:`journal_inputs`) rebuilds the state it had,
object ids included, and the source can go on after the inputs it had given
(:func:`resume_position`).

Durability: the database is in WAL mode. Batches are committed in groups
(``synchronous=NORMAL``: a killed process loses nothing committed, a power
cut may lose the last group, which the source gives again on a restart). A
Verification is committed on its own with ``synchronous=FULL``, which syncs
the write-ahead log to disk before the loop tells the operator it was taken:
a verified victim is never lost (thesis 4.6).

Snapshots: replaying an hour-long mission takes minutes (``benchmarks/
bench_console.py``), so :class:`Snapshots` (a sink after the others) stores the
world model's state (and, through ``extra``, the console's) every few thousand
messages; a restart loads the latest and replays only the inputs after it.
A snapshot is a JSON document and a NumPy ``.npz`` archive (:mod:`.statecodec`):
loading one runs no code it names, so a run folder from someone else is safe to
resume. A snapshot that does not load (damaged, foreign, another version) is a
:class:`SnapshotError`; the console then replays the whole journal instead.
(Older journals' pickled snapshots, in the table ``snapshots``, are never read.)
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

from ..errors import VictimFusionError
from ..messages import message_to_dict
from ..world import Update, WorldModel
from .loop import Input, RunStats, Sink
from .statecodec import StateCodecError, decode_state, encode_state

__all__ = [
    "JOURNAL_FILE",
    "JOURNAL_WHERE",
    "Journal",
    "JournalError",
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
    result TEXT
);
"""


class JournalError(VictimFusionError):
    """A journal that cannot be opened or read (missing, not a journal, corrupt)."""


class SnapshotError(JournalError):
    """A snapshot that cannot be loaded (damaged, foreign, of another version)."""


def _connect(path: Path) -> sqlite3.Connection:
    try:
        db = sqlite3.connect(path, isolation_level=None, check_same_thread=False)
        db.execute("PRAGMA journal_mode=WAL")
        db.executescript(_SCHEMA)
    except sqlite3.DatabaseError as exc:
        raise JournalError(f"{path}: not a victimfusion journal: {exc}") from None
    return db


def _open_existing(run_dir: str | Path) -> tuple[Path, sqlite3.Connection]:
    path = Path(run_dir) / JOURNAL_FILE
    if not path.is_file():
        raise JournalError(f"{run_dir}: no {JOURNAL_FILE}; is this the folder of a console run?")
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        db.execute("SELECT count(*) FROM inputs").fetchone()
    except sqlite3.DatabaseError as exc:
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
        return {k: json.loads(v) for k, v in db.execute("SELECT key, value FROM meta")}
    except (sqlite3.DatabaseError, json.JSONDecodeError) as exc:
        raise JournalError(f"{path}: meta cannot be read: {exc}") from None
    finally:
        db.close()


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
    except sqlite3.DatabaseError as exc:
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
    """
    path, db = _open_existing(run_dir)
    try:
        cursor = db.execute("SELECT seq, message FROM inputs WHERE seq > ? ORDER BY seq", (after,))
        for seq, text in cursor:
            yield Input(f"{JOURNAL_WHERE}{seq}", message=json.loads(text))
    except sqlite3.DatabaseError as exc:
        raise JournalError(f"{path}: cannot be read: {exc}") from None
    finally:
        db.close()


def latest_snapshot(run_dir: str | Path) -> tuple[int, WorldModel, Any] | None:
    """The latest snapshot: (last journal entry in it, world model without occlusion, extra).

    Returns:
        None when the journal has no snapshot.

    Raises:
        JournalError: no journal, or not one.
        SnapshotError: the snapshot cannot be loaded (the journal itself may still replay).
    """
    path, db = _open_existing(run_dir)
    try:
        row = db.execute(
            "SELECT seq, document, arrays FROM state_snapshots ORDER BY seq DESC LIMIT 1"
        ).fetchone()
    except sqlite3.DatabaseError as exc:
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
    if (not isinstance(saved, dict) or not isinstance(saved.get("world"), WorldModel)):
        raise SnapshotError(
            f"{path}: snapshot at entry {row[0]} is not a victimfusion world model's state"
        )
    return int(row[0]), saved["world"], saved.get("extra")


def usable_snapshot(
    run_dir: str | Path, report: Callable[[str], None] | None = None
) -> tuple[int, WorldModel, Any] | None:
    """:func:`latest_snapshot`, or None (replay the whole journal) when it does not load.

    Args:
        run_dir: The run folder.
        report: Gets the :class:`SnapshotError` line when the snapshot is not used.

    Raises:
        JournalError: no journal, or not one.
    """
    try:
        return latest_snapshot(run_dir)
    except SnapshotError as exc:
        if report is not None:
            report(f"SnapshotError: {exc}; replaying the whole journal instead")
        return None


def restore_world(world: WorldModel, saved: WorldModel) -> None:
    """Give ``world`` the state of a snapshot's world model; it keeps its own occlusion test."""
    occlusion = world.occlusion
    world.__dict__.update(saved.__dict__)
    world.occlusion = occlusion


class Journal(Sink):
    """Records every accepted input in ``<run_dir>/journal.sqlite`` (see the module docstring).

    Args:
        run_dir: The run folder (created if missing). An existing journal is
            appended to (a resumed run).
        meta: What the run was started with (JSON-ready), stored once; a
            resumed run keeps the first run's.
        position: Returns the source position of the input being handled
            (:attr:`victimfusion.runtime.merge.MergedSource.position`), or None.
        commit_every: Batches per group commit.
        commit_seconds: Wall-clock seconds after which a group is committed anyway.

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
        self._db: sqlite3.Connection | None = None
        self._open_rows = 0
        self._open_since = 0.0
        self.n_written = 0
        self.n_verifications = 0
        self.last_seq = 0

    def start(self, world: WorldModel) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        db = _connect(self.path)
        db.execute("PRAGMA synchronous=NORMAL")
        for key, value in self.meta.items():
            db.execute(
                "INSERT OR IGNORE INTO meta (key, value) VALUES (?, ?)",
                (key, json.dumps(value, allow_nan=False)),
            )
        self._db = db

    def update(self, item: Input | None, update: Update) -> None:
        if item is None or self._db is None or item.where.startswith(JOURNAL_WHERE):
            return
        message = item.message
        if not isinstance(message, dict):
            message = message_to_dict(message)
        text = json.dumps(message, separators=(",", ":"), allow_nan=False)
        position = self.position() if self.position is not None else None
        if item.where.startswith("operator#"):
            position = None  # not an input of the source
        row = (
            update.kind,
            message.get("stamp"),
            position,
            item.where,
            time.time(),
            text,
            update.track_id,
        )
        insert = (
            "INSERT INTO inputs (kind, stamp, source_position, origin, wall_time, message, "
            "result) VALUES (?, ?, ?, ?, ?, ?, ?)"
        )
        db = self._db
        if update.kind == "batch":
            if self._open_rows == 0:
                db.execute("BEGIN")
                self._open_since = time.monotonic()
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
        if self._db is not None and self._open_rows:
            self._db.execute("COMMIT")
            self._open_rows = 0

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        if self._db is None:
            return
        self._commit()
        self._db.close()
        self._db = None


class Snapshots(Sink):
    """Stores the state every ``every`` journaled messages, so a restart replays only the rest.

    Put it after every sink whose state ``extra`` returns (the console's), so a
    snapshot holds what they have after the same message.

    Args:
        journal: The run's journal (its connection and last entry are used).
        every: Journaled messages between snapshots.
        extra: Returns more state to store with the world model (what
            :func:`~.statecodec.encode_state` takes), or None.
        keep: How many snapshots are kept (the oldest are deleted).
    """

    def __init__(
        self,
        journal: Journal,
        every: int = 5000,
        extra: Callable[[], Any] | None = None,
        keep: int = 2,
    ) -> None:
        self.journal = journal
        self.every = every
        self.extra = extra
        self.keep = keep
        self._world: WorldModel | None = None
        self._since = 0
        self.n_written = 0

    def start(self, world: WorldModel) -> None:
        self._world = world

    def update(self, item: Input | None, update: Update) -> None:
        if item is None or item.where.startswith(JOURNAL_WHERE):
            return
        self._since += 1
        if self._since >= self.every:
            self.write()

    def write(self) -> None:
        """Store a snapshot now (after committing the journal)."""
        db, world = self.journal._db, self._world
        if db is None or world is None or self.journal.last_seq == 0:
            return
        self.journal._commit()
        occlusion, world.occlusion = world.occlusion, None  # a ray caster is rebuilt, not stored
        try:
            extra = None if self.extra is None else self.extra()
            document, arrays = encode_state({"world": world, "extra": extra})
        finally:
            world.occlusion = occlusion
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
        self.n_written += 1
