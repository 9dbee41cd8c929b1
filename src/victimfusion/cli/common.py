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
    "CHECKPOINT_HELP",
    "DEFAULT_CHECKPOINT_S",
    "checkpoint_seconds",
    "check_out_dir",
    "check_writable_file",
    "err",
    "fail",
    "load_config_or_exit",
    "objects_table",
    "out",
    "Signals",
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


#: Stream seconds between the result files a running ``track`` / ``replay`` writes (a killed
#: run keeps the last set); ``--checkpoint N`` changes it, ``--checkpoint off`` turns it off.
DEFAULT_CHECKPOINT_S = 15.0

CHECKPOINT_HELP = (
    f"Write tracks.json/objects.json every N seconds of stream time while the run goes on "
    f"(default {DEFAULT_CHECKPOINT_S:g}; a killed run keeps the last set); 0: after every "
    "message; off: only at the end."
)


def checkpoint_seconds(value: str | None) -> float | None:
    """``--checkpoint``: seconds of stream between result sets, or None for ``off``.

    Raises:
        typer.BadParameter: neither ``off`` nor a number from 0 to 1e9.
    """
    if value is None:
        return DEFAULT_CHECKPOINT_S
    text = value.strip().lower()
    if text in ("off", "none", "no"):
        return None
    try:
        seconds = float(text)
    except ValueError:
        seconds = float("nan")
    if not 0.0 <= seconds <= 1e9:  # NaN too
        raise typer.BadParameter(
            f"{value!r}: give seconds of stream time (0 to 1e9) or 'off'",
            param_hint="'--checkpoint'",
        )
    return seconds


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


class Signals:
    """The first SIGINT or SIGTERM a command got (see :func:`terminate_as_interrupt`).

    Calling it answers "stop now?" (a ``should_stop`` for the runtime loop or
    the simulator).
    """

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self) -> bool:
        return self.signum is not None

    @property
    def exit_code(self) -> int:
        """128 + the signal's number, as a shell reports it: 130 for SIGINT, 143 for SIGTERM."""
        return 128 + (self.signum if self.signum is not None else signal.SIGINT)


@contextlib.contextmanager
def terminate_as_interrupt(
    raise_interrupt: bool = True, signals: Signals | None = None
) -> Iterator[Signals]:
    """Inside the block, SIGTERM acts as Ctrl-C.

    The first SIGINT or SIGTERM is recorded in the :class:`Signals` yielded and
    (with ``raise_interrupt``) raises KeyboardInterrupt, so the runtime loop
    stops and finishes its sinks and the final outputs are written; without it
    only the flag is set, for work that polls it (the simulator, the loop's
    ``should_stop``). Later signals are ignored, so they cannot cut that
    writing short. Exit with ``signals.exit_code`` (130 or 143) afterwards.

    Args:
        raise_interrupt: Raise KeyboardInterrupt at the first signal (else only record it).
        signals: Record into this object (default: a new one).
    """
    signals = signals if signals is not None else Signals()

    def _interrupt(signum: int, frame: object) -> None:
        if signals.signum is None:
            signals.signum = signum
            if raise_interrupt:
                raise KeyboardInterrupt

    try:
        previous = {s: signal.signal(s, _interrupt) for s in (signal.SIGINT, signal.SIGTERM)}
    except ValueError:  # not the main thread: leave signals alone
        yield signals
        return
    try:
        yield signals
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


RESUME_TO_LAST_GOOD_OPTION = typer.Option(
    False, "--resume-to-last-good",
    help="With --resume: a journal damaged at some entry is cut to the entries before it "
    "(the damaged journal is kept beside it as journal.damaged-TIME.sqlite) and the run goes "
    "on from the last good entry.",
)


def keep_good_journal(run_dir: Path | None, wanted: bool) -> None:
    """``--resume-to-last-good``: cut a damaged journal to its good entries (exit 2 if
    there is no ``--resume`` or nothing to resume from)."""
    if not wanted:
        return
    if run_dir is None:
        raise fail("--resume-to-last-good goes with --resume RUN_DIR")
    from ..runtime.journal import JournalError, keep_good_entries

    try:
        kept, decisions, backup = keep_good_entries(run_dir)
    except JournalError as exc:
        raise fail(str(exc)) from None
    if backup is not None:
        say(f"{run_dir}: the journal now holds its {kept} good entries ({decisions} of them "
            f"operator decisions from after the damage); the damaged journal is kept as "
            f"{backup.name}")
