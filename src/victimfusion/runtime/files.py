"""Result files written so that an interrupted run never leaves a corrupt or mixed set.

The files that belong together (``tracks.json``, ``objects.json`` and
``manifest.json`` with the stamp and their SHA-256) are written as one *set*:
each write goes into a new folder ``checkpoints/NNNNNN/`` (written and synced
under a temporary name, then renamed), and then one symlink, ``current``, is
swapped to it with a single atomic rename::

    out/
      current -> checkpoints/000007     the last complete set (one rename swaps it)
      checkpoints/000006/               the set before (kept for a reader still on it)
      checkpoints/000007/tracks.json, objects.json, manifest.json
      tracks.json -> current/tracks.json       for users and tools: always a whole file
      objects.json -> current/objects.json
      manifest.json -> current/manifest.json

A kill at any moment leaves ``current`` on the last complete set, a full disk
leaves it where it was. A reader that needs files of one set resolves
``current`` once and reads from that folder (:func:`read_result_set`); opening
the top-level names one after the other could straddle a swap. A folder
written before this layout (plain files) is still read, and its manifest
checked.

The set also holds ``coverage.json``, the live companion of ``objects.json``
(where each feature type's sensors looked, counted from the accepted batches as
they arrive; format in :mod:`victimfusion.coverage`), with its SHA-256 in the
manifest.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Any

from ..coverage import CoverageCounter
from ..errors import VictimFusionError
from ..messages import FeatureBatch, parse_message
from ..output import (
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    json_document,
    replace_temp,
)
from ..world import Update, WorldModel
from .loop import Input, RunStats, Sink

__all__ = [
    "CHECKPOINTS",
    "CURRENT",
    "RESULT_FILES",
    "ResultFiles",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "read_result_set",
    "write_result_set",
]

#: The files of one set, in the order they are written (manifest last).
RESULT_FILES = ("tracks.json", "objects.json", "manifest.json")
CHECKPOINTS = "checkpoints"
CURRENT = "current"
KEEP_SETS = 2  # the current set and the one before, for a reader that resolved it
_SET_NAME = re.compile(r"[0-9]{6,}")


def write_result_set(
    out_dir: str | Path,
    tracks: dict[str, Any],
    objects: dict[str, Any],
    messages: int,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write one complete set and make it ``current`` (see the module doc).

    Args:
        out_dir: The run folder (created if missing).
        tracks: The ``tracks.json`` document.
        objects: The ``objects.json`` document (its ``stamp`` is the set's).
        messages: The messages the world model had taken (for the manifest).
        extra: More documents of the set by file name (``coverage.json``),
            hashed in the manifest and linked at the top level like the others.

    Returns:
        The new set's folder.

    Raises:
        OSError: the disk is full, the folder is gone, ...; ``current`` still
            names the previous complete set and no partial set is left.
        ValueError: a document holds NaN or infinity (never written).
    """
    out = Path(out_dir)
    data = {"tracks.json": json_document(tracks), "objects.json": json_document(objects)}
    for file, document in (extra or {}).items():
        data[file] = json_document(document)
    manifest = {
        "stamp": objects.get("stamp"),
        "messages": messages,
        "sha256": {name: hashlib.sha256(b).hexdigest() for name, b in data.items()},
    }
    sets = out / CHECKPOINTS
    sets.mkdir(parents=True, exist_ok=True)
    numbers = _set_numbers(sets)
    name = f"{(numbers[-1] + 1) if numbers else 1:06d}"
    manifest["checkpoint"] = name
    data["manifest.json"] = json_document(manifest)
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.", suffix=".tmp", dir=sets))
    try:
        for file, content in data.items():
            with open(tmp / file, "wb") as fh:
                fh.write(content)
                fh.flush()
                os.fsync(fh.fileno())
        os.rename(tmp, sets / name)  # the set is complete under its name ...
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _point(out / CURRENT, f"{CHECKPOINTS}/{name}")  # ... and current swaps to it at once
    for file in (*RESULT_FILES, *(extra or {})):
        link = out / file
        if not (link.is_symlink() and os.readlink(link) == f"{CURRENT}/{file}"):
            _point(link, f"{CURRENT}/{file}")
    _prune(sets, keep=name)
    return sets / name


def _set_numbers(sets: Path) -> list[int]:
    return sorted(int(p) for p in os.listdir(sets) if _SET_NAME.fullmatch(p))


def _point(link: Path, target: str) -> None:
    """Make ``link`` a symlink to ``target`` with one atomic rename (over whatever was there)."""
    tmp = link.with_name(f".{link.name}.{os.getpid()}.tmp")
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)
    os.symlink(target, tmp)
    replace_temp(tmp, link)


def _prune(sets: Path, keep: str) -> None:
    """Remove all but the last KEEP_SETS sets, and sets a killed write left half-made."""
    numbers = _set_numbers(sets)
    for n in numbers[:-KEEP_SETS]:
        gone = sets / f".{n:06d}.old.tmp"  # renamed first: a kill never leaves half a set
        with contextlib.suppress(FileNotFoundError):
            os.rename(sets / f"{n:06d}", gone)
        shutil.rmtree(gone, ignore_errors=True)
    for p in os.listdir(sets):
        if p.startswith(".") and p.endswith(".tmp") and not p.startswith(f".{keep}."):
            shutil.rmtree(sets / p, ignore_errors=True)


def read_result_set(run_dir: str | Path) -> dict[str, Any]:
    """The ``tracks``, ``objects`` and ``manifest`` documents of one set of a run folder.

    Resolves ``current`` once and reads the three files of that set (again,
    if a writer removed it meanwhile); a folder of the older layout (plain
    files, ``manifest.json`` optional) is read as it is.

    Returns:
        ``{"tracks": ..., "objects": ..., "manifest": ... or None, "folder": Path}``.

    Raises:
        VictimFusionError: no results, a file that is not JSON, or files that
            do not match their manifest (a set mixed from two writes).
    """
    run_dir = Path(run_dir)
    for _ in range(10):
        current = run_dir / CURRENT
        folder = run_dir / os.readlink(current) if current.is_symlink() else run_dir
        try:
            return _read_set(folder, required_manifest=folder != run_dir)
        except FileNotFoundError:
            if folder == run_dir:
                break
            continue  # the set was pruned after we resolved it: resolve again
    missing = [n for n in RESULT_FILES[:2] if not (run_dir / n).is_file()]
    raise VictimFusionError(
        f"{run_dir}: no {' or '.join(missing) or 'complete result set'}; "
        "is this the folder of a run?"
    )


def _read_set(folder: Path, required_manifest: bool) -> dict[str, Any]:
    raw = {name: (folder / name).read_bytes() for name in RESULT_FILES[:2]}
    manifest = None
    if required_manifest or (folder / "manifest.json").exists():
        raw_manifest = (folder / "manifest.json").read_bytes()
        manifest = _parse(folder / "manifest.json", raw_manifest)
        sha = manifest.get("sha256") if isinstance(manifest, dict) else None
        for name, content in raw.items():
            if not isinstance(sha, dict) or sha.get(name) != hashlib.sha256(content).hexdigest():
                raise VictimFusionError(
                    f"{folder / name}: does not match {folder / 'manifest.json'} (edited "
                    "since, or a set mixed from two writes by a run stopped meanwhile)"
                )
    out: dict[str, Any] = {
        name.removesuffix(".json"): _parse(folder / name, b) for name, b in raw.items()
    }
    out["manifest"], out["folder"] = manifest, folder
    return out


def _parse(path: Path, data: bytes) -> Any:
    def no_constant(c: str) -> None:
        raise ValueError(f"{c} is not JSON")

    try:
        return json.loads(data.decode("utf-8"), parse_constant=no_constant)
    except (UnicodeDecodeError, ValueError) as exc:
        raise VictimFusionError(f"{path}: cannot be read as JSON: {exc}") from None


class ResultFiles(Sink):
    """The result set (``tracks.json``, ``objects.json``, ``manifest.json``) of a run folder.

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
        """Write a new set for the world model's current state and make it current.

        Raises:
            OSError: the disk is full, the folder is gone, ...; the previous
                set is intact and still current.
        """
        extra = {} if self.coverage is None else {"coverage.json": self.coverage.document()}
        write_result_set(
            self.out_dir, world.tracks_document(), world.objects_document(), world.n_handled,
            extra,
        )
        self.n_written += 1
