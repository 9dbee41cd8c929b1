"""Result files written so that an interrupted run never leaves a corrupt or mixed set.

Every file is written atomically (:mod:`victimfusion.output`). :class:`ResultFiles`
writes ``tracks.json``, ``objects.json`` and their live companion
``coverage.json`` (where each feature type's sensors looked, counted from the
accepted batches as they arrive; format in :mod:`victimfusion.coverage`) and
then ``manifest.json`` with the stamp and the SHA-256 of all three: a set
whose hashes do not match the manifest was mixed from two writes.
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
from pathlib import Path

from ..coverage import CoverageCounter
from ..messages import FeatureBatch, parse_message
from ..output import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    json_document,
    write_temp,
)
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
        coverage: Also count and write ``coverage.json`` (looks per 0.25 m cell
            and feature type, with the world model's occlusion test); False:
            only tracks, objects and the manifest.
    """

    def __init__(
        self,
        out_dir: str | Path,
        checkpoint_every: float | None = None,
        coverage: bool = True,
    ) -> None:
        self.out_dir = Path(out_dir)
        self.checkpoint_every = checkpoint_every
        self.coverage = CoverageCounter() if coverage else None
        self._last_checkpoint = -math.inf
        self._world: WorldModel | None = None
        self.n_written = 0

    def start(self, world: WorldModel) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self._world = world

    def update(self, item: Input | None, update: Update) -> None:
        if self.coverage is not None and item is not None and update.kind == "batch":
            message = item.message
            if isinstance(message, dict) and isinstance(message.get("sensor"), dict):
                # parse (again) only the views the counter takes (min_interval)
                sensor = message["sensor"]
                due = self.coverage.due(
                    str(sensor.get("frame", "sensor")),
                    str(message.get("feature_type")),
                    float(message.get("stamp", 0.0)),
                )
                message = parse_message(message) if due else None
            if isinstance(message, FeatureBatch) and self._world is not None:
                self.coverage.observe(message, self._world.occlusion)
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
        if self.coverage is not None:
            documents["coverage.json"] = self.coverage.document()
        data = {name: json_document(doc) for name, doc in documents.items()}
        manifest = {
            "stamp": world.stamp,
            "messages": world.n_handled,
            "sha256": {name: hashlib.sha256(b).hexdigest() for name, b in data.items()},
        }
        data["manifest.json"] = json_document(manifest)
        temps: dict[str, str] = {}
        try:
            for name, content in data.items():
                temps[name] = write_temp(self.out_dir / name, content)
            for name, tmp in temps.items():
                os.replace(tmp, self.out_dir / name)
        except BaseException:
            for tmp in temps.values():
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(tmp)
            raise
        self.n_written += 1
