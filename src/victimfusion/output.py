"""Where and how commands write their results: run folders and files written atomically.

Every file is written to a temporary name in its folder and renamed over the
old one (``os.replace`` is atomic on POSIX), so a reader sees the previous
complete file or the new complete file, never half of one.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

__all__ = [
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "default_run_dir",
    "json_document",
    "replace_temp",
    "save_map",
    "write_json",
    "write_temp",
]


def default_run_dir(kind: str) -> Path:
    """A new folder name under ``runs/`` for a command's output: ``runs/<kind>-<time>``."""
    base = Path("runs") / f"{kind}-{time.strftime('%Y%m%d-%H%M%S')}"
    path, n = base, 1
    while path.exists():
        n += 1
        path = base.with_name(f"{base.name}-{n}")
    return path


def write_temp(path: str | Path, data: bytes) -> str:
    """Write ``data`` to a synced temporary file beside ``path``; returns its name.

    Raises:
        OSError: the folder is not writable, the disk is full, ...
    """
    path = Path(path)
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


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename (fsync'd).

    Raises:
        OSError: the folder is not writable, the disk is full, ...; the old
            file (if any) is left as it was.
    """
    replace_temp(write_temp(path, data), path)


def replace_temp(tmp: str | Path, path: str | Path) -> None:
    """Rename the temporary ``tmp`` over ``path`` in one step; on failure ``tmp`` is removed.

    Raises:
        OSError: the rename failed; ``path`` is left as it was.
    """
    try:
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """:func:`atomic_write_bytes` for UTF-8 text."""
    atomic_write_bytes(path, text.encode("utf-8"))


def json_document(document: Any) -> bytes:
    """A strict JSON document (indented, final newline) as UTF-8 bytes.

    Raises:
        ValueError: the document holds NaN or infinity (not JSON).
    """
    return (json.dumps(document, indent=2, allow_nan=False) + "\n").encode("utf-8")


def atomic_write_json(path: str | Path, document: Any) -> None:
    """Write a strict JSON document atomically (see :func:`json_document`)."""
    atomic_write_bytes(path, json_document(document))


write_json = atomic_write_json


def save_map(grid: Any, out_dir: str | Path) -> None:
    """``map.yaml`` + ``map.pgm`` of an OccupancyGrid, written in a temporary folder
    and renamed into ``out_dir`` (the image first: the YAML names it)."""
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory(dir=out_dir, prefix=".map-") as tmp:
        grid.save(Path(tmp) / "map.yaml")
        for name in ("map.pgm", "map.yaml"):
            os.replace(Path(tmp) / name, out_dir / name)
