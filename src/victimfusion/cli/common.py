"""What every command shares: the consoles, the error exit and config loading."""

from __future__ import annotations

import sys
from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

from ..config import Config, load_config
from ..errors import ConfigError
from ..messages import ObjectSnapshot

__all__ = ["err", "fail", "load_config_or_exit", "objects_table", "out", "say"]

# Piped output is not cut at 80 columns: tables keep whole type names. User text
# (file names, messages) is never read as rich markup or emoji codes.
out = Console(soft_wrap=True, width=None if sys.stdout.isatty() else 160, emoji=False)
err = Console(stderr=True, soft_wrap=True, emoji=False)


def say(line: str) -> None:
    """One line of user-facing text on stderr, printed as it is (no markup, no emoji)."""
    err.print(line, highlight=False, markup=False)


def fail(message: str, code: int = 2) -> typer.Exit:
    """Print ``error: message`` on stderr; ``raise fail(...)`` exits with ``code``."""
    err.print("[bold red]error:[/] ", end="", highlight=False)
    err.print(message, highlight=False, markup=False)
    return typer.Exit(code)


def load_config_or_exit(path: Path | None) -> Config:
    """The config (built-in default, or ``path`` merged onto it); exit 2 with the error."""
    try:
        return load_config(path)
    except ConfigError as exc:
        raise fail(str(exc)) from None


def objects_table(objects: list[ObjectSnapshot], title: str = "Objects") -> Table:
    """A rich table of objects: id, type, position, radius, probability, tracks."""
    table = Table(title=title, title_justify="left")
    for col in ("id", "type", "x", "y", "z", "radius", "P", "tracks"):
        table.add_column(col, justify="right" if col in "x y z radius P" else "left")
    for o in objects:
        table.add_row(
            o.id,
            o.type,
            *(f"{c:.2f}" for c in o.position),
            f"{o.radius:.2f}",
            f"{o.probability:.3f}",
            ", ".join(o.tracks),
        )
    return table
