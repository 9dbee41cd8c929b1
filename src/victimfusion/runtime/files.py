"""Result files written so that an interrupted run never leaves a corrupt or mixed set.

Every file is written atomically (:mod:`victimfusion.output`). :class:`ResultFiles`
writes ``tracks.json`` and ``objects.json`` and then ``manifest.json`` with
the stamp and the SHA-256 of both: a set whose hashes do not match the
manifest was mixed from two writes.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

from ..output import atomic_write_bytes, atomic_write_json, atomic_write_text, json_document
from ..world import Update, WorldModel
from .loop import Input, RunStats, Sink

__all__ = ["ResultFiles", "atomic_write_bytes", "atomic_write_json", "atomic_write_text"]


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
        """Write the three files for the world model's current state."""
        files = {
            "tracks.json": world.tracks_document(),
            "objects.json": world.objects_document(),
        }
        hashes = {}
        for name, document in files.items():
            data = json_document(document)
            atomic_write_bytes(self.out_dir / name, data)
            hashes[name] = hashlib.sha256(data).hexdigest()
        atomic_write_json(
            self.out_dir / "manifest.json",
            {"stamp": world.stamp, "messages": world.n_handled, "sha256": hashes},
        )
        self.n_written += 1
