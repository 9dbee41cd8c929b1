"""Result files written so that an interrupted run never leaves a corrupt or mixed set.

Every file is written to a temporary name in its folder and renamed over the
old one (``os.replace`` is atomic on POSIX), so a reader sees the previous
complete file or the new complete file, never half of one. :class:`ResultFiles`
writes ``tracks.json`` and ``objects.json`` and then ``manifest.json`` with
the stamp and the SHA-256 of both: a set whose hashes do not match the
manifest was mixed from two writes.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from ..world import Update, WorldModel
from .loop import Input, RunStats, Sink

__all__ = ["ResultFiles", "atomic_write_bytes", "atomic_write_json", "atomic_write_text"]


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (fsync'd).

    Raises:
        OSError: the folder is not writable, the disk is full, ...; the old
            file (if any) is left as it was.
    """
    path = Path(path)
    tmp = _write_temp(path, data)
    try:
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """:func:`atomic_write_bytes` for UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | Path, document: Any) -> None:
    """Write a strict JSON document (indented, final newline) atomically.

    Raises:
        ValueError: the document holds NaN or infinity (not JSON).
    """
    atomic_write_text(path, json.dumps(document, indent=2, allow_nan=False) + "\n")


class ResultFiles(Sink):
    """``tracks.json``, ``objects.json`` and ``manifest.json`` of a run folder.

    Args:
        out_dir: The run folder (created if missing).
        checkpoint_every: Stream seconds between checkpoints while the run
            goes on (a killed run keeps the last one); None writes only at
            the end.
    """

    def __init__(self, out_dir: str | Path, checkpoint_every: float | None = None) -> None:
        self.out_dir = Path(out_dir)
        self.checkpoint_every = checkpoint_every
        self._last_checkpoint = -math.inf
        self._world: WorldModel | None = None
        self.n_written = 0

    def start(self, world: WorldModel) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self._world = world

    def update(self, item: Input | None, update: Update) -> None:
        if self.checkpoint_every is None or update.stamp is None or self._world is None:
            return
        if update.stamp - self._last_checkpoint >= self.checkpoint_every:
            self.write(self._world)
            self._last_checkpoint = update.stamp

    def finish(self, world: WorldModel, stats: RunStats) -> None:
        self.write(world)

    def write(self, world: WorldModel) -> None:
        """Write the three files for the world model's current state.

        All three are written and synced under temporary names first, then
        renamed one right after the other, manifest last: a failure while
        writing (a full disk) leaves the previous set as it was, and a kill
        can only fall between two renames, which the manifest's hashes reveal.

        Raises:
            OSError: the disk is full, the folder is gone, ...; the previous
                files are intact.
        """
        documents = {
            "tracks.json": world.tracks_document(),
            "objects.json": world.objects_document(),
        }
        data = {
            name: (json.dumps(doc, indent=2, allow_nan=False) + "\n").encode("utf-8")
            for name, doc in documents.items()
        }
        manifest = {
            "stamp": world.stamp,
            "messages": world.n_handled,
            "sha256": {name: hashlib.sha256(b).hexdigest() for name, b in data.items()},
        }
        data["manifest.json"] = (json.dumps(manifest, indent=2) + "\n").encode("utf-8")
        temps: dict[str, str] = {}
        try:
            for name, content in data.items():
                temps[name] = _write_temp(self.out_dir / name, content)
            for name, tmp in temps.items():
                os.replace(tmp, self.out_dir / name)
        except BaseException:
            for tmp in temps.values():
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(tmp)
            raise
        self.n_written += 1


def _write_temp(path: Path, data: bytes) -> str:
    """Write ``data`` to a synced temporary file beside ``path``; returns its name."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return tmp
