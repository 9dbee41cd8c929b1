"""What every command shares: the consoles, the error exit and config loading."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import tempfile
import warnings
from collections.abc import Iterator
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table
from rich.text import Text

from ..config import Config, ConfigDeprecationWarning, load_config
from ..errors import ConfigError
from ..messages import ObjectSnapshot

__all__ = [
    "check_out_dir",
    "check_writable_file",
    "err",
    "fail",
    "load_config_or_exit",
    "objects_table",
    "out",
    "say",
    "terminate_as_interrupt",
]

# Piped output is not cut at 80 columns: tables keep whole type names. User text
# (file names, messages) is never read as rich markup or emoji codes.
out = Console(soft_wrap=True, width=None if sys.stdout.isatty() else 160, emoji=False)
err = Console(stderr=True, soft_wrap=True, emoji=False)

_format_warning = warnings.formatwarning


def _cli_format_warning(message, category, filename, lineno, line=None) -> str:  # noqa: ANN001
    """An old config key reads as ``warning: ...`` (once per key), not as a traceback line."""
    if issubclass(category, ConfigDeprecationWarning):
        return f"warning: {message}\n"
    return _format_warning(message, category, filename, lineno, line)


warnings.formatwarning = _cli_format_warning


def say(line: str) -> None:
    """One line of user-facing text on stderr, printed as it is (no markup, no emoji)."""
    err.print(line, highlight=False, markup=False)


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print ``error: message`` on stderr; ``raise fail(...)`` exits with ``code``."""
    err.print("[bold red]error:[/] ", end="", highlight=False)
    err.print(message, highlight=False, markup=False)
    return typer.Exit(code)


def check_out_dir(path: Path) -> None:
    """Make sure ``path`` is a folder results can be written to, before any work starts.

    Creates the folder (and its parents) and writes and removes a probe file,
    so a file in the way, a path under a file, a read-only or full file
    system is found now, not after an hour of replay. Exits 2 with the reason.
    """
    if path.exists() and not path.is_dir():
        raise fail(f"{path}: --out is a file, not a folder")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise fail(f"{path}: --out lies under {parent}, which is a file")
            break
    try:
        path.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise fail(f"{path}: cannot write results there: {exc.strerror}") from None


def check_writable_file(path: Path, what: str) -> None:
    """Make sure a file can be written at ``path`` (its folder exists and takes files)."""
    if path.is_dir():
        raise fail(f"{path}: {what} is a folder, not a file name")
    folder = path.parent
    if not folder.is_dir():
        raise fail(f"{path}: {what}: no folder {folder}")
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-test-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise fail(f"{path}: {what}: cannot write there: {exc.strerror}") from None


@contextlib.contextmanager
def terminate_as_interrupt() -> Iterator[None]:
    """Inside the block, SIGTERM acts as Ctrl-C: the first SIGINT or SIGTERM raises
    KeyboardInterrupt (the runtime loop stops and finishes its sinks, so the final
    outputs are written); later ones are ignored, so they cannot cut that writing short.
    """
    raised = False

    def _interrupt(signum: int, frame: object) -> None:
        nonlocal raised
        if not raised:
            raised = True
            raise KeyboardInterrupt

    try:
        previous = {s: signal.signal(s, _interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def load_config_or_exit(path: Path | None) -> Config:
    """The config (built-in default, or ``path`` merged onto it); exit 2 with the error."""
    try:
        return load_config(path)
    except ConfigError as exc:
        raise fail(str(exc)) from None


def objects_table(objects: list[ObjectSnapshot], title: str = "Objects") -> Table:
    """A rich table of objects: id, type, position, radius, probability, tracks."""
    table = Table(title=Text(title), title_justify="left")  # a title names user files
    for col in ("id", "type", "x", "y", "z", "radius", "P", "tracks"):
        table.add_column(col, justify="right" if col in "x y z radius P" else "left")
    for o in objects:
        table.add_row(
            Text(o.id),
            Text(o.type),
            *(f"{c:.2f}" for c in o.position),
            f"{o.radius:.2f}",
            f"{o.probability:.3f}",
            Text(", ".join(o.tracks)),
        )
    return table
