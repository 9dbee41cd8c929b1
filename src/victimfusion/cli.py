"""The ``victimfusion`` command line.

victimfusion track [INPUT.jsonl|-] [--out DIR] [--config FILE]
victimfusion detect [--color IMG] [--depth IMG] [--thermal IMG] ...
victimfusion config show [--config FILE]
victimfusion config check FILE
victimfusion run [SCENARIO] ...        (the simulator, when installed)
"""

from __future__ import annotations

import io
import sys
from collections.abc import Iterator
from importlib import resources
from pathlib import Path
from typing import IO

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from .config import Config, load_config
from .errors import ConfigError, MessageError, VictimFusionError
from .messages import ObjectSnapshot, parse_line
from .output import default_run_dir, write_json
from .world import WorldModel

app = typer.Typer(
    help="Victim detection for search-and-rescue robots (feature tracking, fusion, "
    "classification, verification).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
config_app = typer.Typer(help="Show or check a configuration file.", no_args_is_help=True)
app.add_typer(config_app, name="config")

# Piped output is not cut at 80 columns: tables keep whole type names.
out = Console(soft_wrap=True, width=None if sys.stdout.isatty() else 160)
err = Console(stderr=True, soft_wrap=True)

EXAMPLE_STREAM = "examples/arena.jsonl"


def _fail(message: str, code: int = 2) -> typer.Exit:
    err.print(f"[bold red]error:[/] {message}", highlight=False)
    return typer.Exit(code)


def _load_config_or_exit(path: Path | None) -> Config:
    try:
        return load_config(path)
    except ConfigError as exc:
        raise _fail(str(exc)) from None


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


# ------------------------------------------------------------------------- track


def _open_stream(source: str | None) -> tuple[str, IO[bytes], int | None]:
    """(name, byte stream, size in bytes or None) of the input; lines are decoded one by one."""
    if source is None:
        data = resources.files("victimfusion").joinpath(EXAMPLE_STREAM).read_bytes()
        return f"<built-in example {EXAMPLE_STREAM}>", io.BytesIO(data), len(data)
    if source == "-":
        return "<stdin>", sys.stdin.buffer, None
    path = Path(source)
    try:
        return str(path), path.open("rb"), path.stat().st_size
    except FileNotFoundError:
        raise _fail(f"{path}: no such input file") from None
    except IsADirectoryError:
        raise _fail(f"{path}: is a directory, expected a JSON-lines file") from None
    except OSError as exc:
        raise _fail(f"{path}: cannot read: {exc.strerror}") from None


def _lines_with_progress(stream: IO[bytes], size: int | None, name: str) -> Iterator[bytes]:
    show = err.is_terminal and size is not None and size > 1_000_000
    with Progress(
        TextColumn("[bold]replaying[/] {task.description}"),
        BarColumn(),
        TextColumn("{task.percentage:>3.0f}%"),
        TimeElapsedColumn(),
        console=err,
        transient=True,
        disable=not show,
    ) as progress:
        task = progress.add_task(Path(name).name, total=size)
        for line in stream:
            progress.advance(task, len(line))
            yield line


@app.command()
def track(
    input: str | None = typer.Argument(
        None,
        metavar="[INPUT]",
        help="JSON-lines stream of FeatureBatch/Verification messages; '-' reads stdin; "
        "omitted: the built-in example stream.",
    ),
    out_dir: Path | None = typer.Option(
        None, "--out", "-o", help="Output folder (default: a new folder under runs/)."
    ),
    config: Path | None = typer.Option(None, "--config", "-c", help="YAML config file."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print only errors."),
) -> None:
    """Replay a stream of features through the world model; write tracks.json and objects.json.

    A line that is not a valid message is reported with its line number and
    skipped; the replay goes on.
    """
    cfg = _load_config_or_exit(config)
    try:
        wm = WorldModel(cfg)
    except VictimFusionError as exc:
        raise _fail(str(exc)) from None
    name, stream, size = _open_stream(input)
    n_lines = n_bad = 0
    try:
        for lineno, raw in enumerate(_lines_with_progress(stream, size, name), start=1):
            if not raw.strip():
                continue
            n_lines += 1
            try:
                handled = wm.handle(parse_line(raw.decode("utf-8")))
            except UnicodeDecodeError as exc:
                n_bad += 1
                err.print(
                    f"{name}:{lineno}: skipped: not UTF-8 text ({exc.reason} at byte {exc.start})",
                    highlight=False,
                    markup=False,
                )
                continue
            except MessageError as exc:
                n_bad += 1
                err.print(f"{name}:{lineno}: skipped: {exc}", highlight=False, markup=False)
                continue
            except Exception as exc:  # a bug must not lose the whole replay's results
                n_bad += 1
                err.print(
                    f"{name}:{lineno}: skipped after an internal error (please report it "
                    f"with this line): {type(exc).__name__}: {exc}",
                    highlight=False,
                    markup=False,
                )
                continue
            for warning in handled.batch.warnings if handled.batch else ():
                err.print(f"{name}:{lineno}: warning: {warning}", highlight=False, markup=False)
    finally:
        if stream is not sys.stdin.buffer:
            stream.close()

    out_dir = out_dir or default_run_dir("track")
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        write_json(out_dir / "tracks.json", wm.tracks_document())
        write_json(out_dir / "objects.json", wm.objects_document())
    except OSError as exc:
        raise _fail(f"{out_dir}: cannot write output: {exc.strerror}") from None
    objects = wm.objects()
    if not quiet:
        out.print(objects_table(objects, title=f"Objects after {name}"))
        out.print(
            f"{n_lines} messages, {n_bad} skipped; {len(wm.tracks())} tracks, "
            f"{len(objects)} objects -> {out_dir}/tracks.json, {out_dir}/objects.json",
            highlight=False,
        )


# ------------------------------------------------------------------------ config


@config_app.command("show")
def config_show(
    config: Path | None = typer.Option(
        None, "--config", "-c", help="A config file to merge onto the built-in default."
    ),
) -> None:
    """Print the effective configuration as YAML."""
    cfg = _load_config_or_exit(config)
    sys.stdout.write(f"# effective config from {cfg.source}\n{cfg.to_yaml()}")


@config_app.command("check")
def config_check(
    file: Path = typer.Argument(..., help="The YAML config file to validate."),
) -> None:
    """Validate a config file; exit 2 with the error when it is invalid."""
    cfg = _load_config_or_exit(file)
    out.print(
        f"{file}: ok ({len(cfg.feature_types)} feature types, {len(cfg.object_types)} object "
        f"types, {len(cfg.detectors)} detectors)",
        highlight=False,
    )


def main() -> None:  # pragma: no cover - the console script
    app()


def _register_subsystem_commands() -> None:
    """Commands that live beside their subsystem: detect (detectors), run and evaluate (sim)."""
    from .detectors.commands import register as register_detect
    from .sim.commands import register as register_sim

    register_detect(app)
    register_sim(app)
    __import__("victimfusion.learn", fromlist=["register"]).register(app)


_register_subsystem_commands()

if __name__ == "__main__":  # pragma: no cover
    main()
