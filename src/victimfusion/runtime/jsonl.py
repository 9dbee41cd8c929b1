"""JSON lines in and out: the FeatureBatch / Verification stream of DESIGN.md.

:class:`JsonlSource` reads a stream (a file, stdin or the built-in example)
line by line as :class:`~victimfusion.runtime.loop.Input` pieces;
:class:`JsonlWriter` writes the messages the world model accepted, so a run's
``features.jsonl`` can be tracked again with ``victimfusion track``.
"""

from __future__ import annotations

import io
import json
import os
import sys
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import IO, Any

from ..errors import MessageError, VictimFusionError
from ..messages import message_to_dict, parse_line
from ..world import Update
from .loop import Input, RunStats, Sink

__all__ = [
    "EXAMPLE_STREAM",
    "JsonlSource",
    "JsonlWriter",
    "SourceError",
    "jsonl_line",
    "read_messages",
    "sniff_format",
]

#: The built-in example stream (``victimfusion track`` without an input).
EXAMPLE_STREAM = "examples/arena.jsonl"

_MAGIC = (
    (b"\x89MCAP", "an MCAP file"),
    (b"#ROSBAG V2.0", "a ROS 1 bag"),
    (b"SQLite format 3\x00", "an SQLite database (a ROS 2 bag's .db3 file?)"),
)


class SourceError(VictimFusionError):
    """An input that cannot be read at all (missing, a directory, a recording, ...)."""


def sniff_format(head: bytes) -> str | None:
    """What a file is when it is a recording, not JSON lines: ``an MCAP file``, ... or None."""
    for magic, what in _MAGIC:
        if head.startswith(magic):
            return what
    return None


def jsonl_line(message: Any) -> str:
    """One message (a dict or a message model) as a compact, strict JSON line with newline."""
    if not isinstance(message, dict):
        message = message_to_dict(message)
    return json.dumps(message, separators=(",", ":"), allow_nan=False) + "\n"


def read_messages(path: str | Path) -> list[dict[str, Any]]:
    """Every message of a JSON-lines file, strictly (a run folder's ``features.jsonl``).

    Raises:
        SourceError: the file cannot be read.
        MessageError: ``file:line: what is wrong`` for the first bad line.
    """
    messages = []
    with JsonlSource(path) as source:
        for item in source:
            if item.error is not None:
                raise MessageError(f"{item.where}: {item.error}")
            messages.append(message_to_dict(item.message))
    return messages


class JsonlSource:
    """A JSON-lines stream of messages, line by line.

    Args:
        source: A file path, ``"-"`` for stdin, or None for the built-in example.

    Raises:
        SourceError: on entering: no such file, a directory, or a recording
            (MCAP, ROS bag) that ``victimfusion replay`` reads instead.

    Each line becomes an :class:`Input` with ``where = "<name>:<line>"``; a
    line that is not UTF-8 or not JSON carries the error instead, so the loop
    reports and skips it. Blank lines are passed over.
    """

    def __init__(self, source: str | Path | None) -> None:
        self.source = source
        self.name = ""
        self.size: int | None = None
        self.position = 0
        self._stream: IO[bytes] | None = None

    def __enter__(self) -> JsonlSource:
        source = self.source
        if source is None:
            data = resources.files("victimfusion").joinpath(EXAMPLE_STREAM).read_bytes()
            self.name, self._stream, self.size = (
                f"<built-in example {EXAMPLE_STREAM}>", io.BytesIO(data), len(data)
            )
        elif str(source) == "-":
            self.name, self._stream = "<stdin>", sys.stdin.buffer
        else:
            path = Path(source)
            if path.is_dir():
                if (path / "metadata.yaml").is_file():
                    raise SourceError(
                        f"{path}: is a ROS 2 bag folder, not a JSON-lines file: use "
                        f"`victimfusion replay {path}`"
                    )
                raise SourceError(f"{path}: is a directory, expected a JSON-lines file")
            try:
                stream = path.open("rb")
            except FileNotFoundError:
                raise SourceError(f"{path}: no such input file") from None
            except OSError as exc:
                raise SourceError(f"{path}: cannot read: {exc.strerror}") from None
            head = stream.read(16)
            what = sniff_format(head)
            if what is not None:
                stream.close()
                raise SourceError(
                    f"{path}: this is {what}, not a JSON-lines file of messages: use "
                    f"`victimfusion replay {path}`"
                )
            stream.seek(0)
            try:
                self.size = os.fstat(stream.fileno()).st_size
            except OSError:
                self.size = None
            self.name, self._stream = str(path), stream
        return self

    def __exit__(self, *exc: object) -> None:
        if self._stream is not None and self._stream is not sys.stdin.buffer:
            self._stream.close()
        self._stream = None

    def __iter__(self) -> Iterator[Input]:
        if self._stream is None:
            raise RuntimeError("use JsonlSource as a context manager: with JsonlSource(...) as s")
        for lineno, raw in enumerate(self._stream, start=1):
            self.position += len(raw)
            if not raw.strip():
                continue
            where = f"{self.name}:{lineno}"
            try:
                text = raw.decode("utf-8")
            except UnicodeDecodeError as exc:
                yield Input(where, error=f"not UTF-8 text ({exc.reason} at byte {exc.start})")
                continue
            try:
                yield Input(where, message=parse_line(text))
            except MessageError as exc:
                yield Input(where, error=str(exc))


class JsonlWriter(Sink):
    """Writes every accepted message as one JSON line (``features.jsonl``).

    The file is written as ``<name>.part`` and renamed when the run finishes;
    it is flushed to disk every ``flush_every`` messages, so a killed run
    keeps the ``.part`` file up to its last flush.
    """

    def __init__(self, path: str | Path, flush_every: int = 1000) -> None:
        self.path = Path(path)
        self.part = self.path.with_name(self.path.name + ".part")
        self.flush_every = flush_every
        self._fh: IO[str] | None = None
        self.n_written = 0

    def start(self, world: Any) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = self.part.open("w", encoding="utf-8")

    def update(self, item: Input | None, update: Update) -> None:
        if item is None or self._fh is None:
            return
        self._fh.write(jsonl_line(item.message))
        self.n_written += 1
        if self.n_written % self.flush_every == 0:
            self._fh.flush()

    def finish(self, world: Any, stats: RunStats) -> None:
        if self._fh is None:
            return
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._fh.close()
        self._fh = None
        os.replace(self.part, self.path)
