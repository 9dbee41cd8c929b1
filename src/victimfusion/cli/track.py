"""``victimfusion track``: a JSON-lines stream of features through the world model."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from ..errors import VictimFusionError
from ..output import default_run_dir
from ..runtime import JsonlSource, SourceError
from ..runtime.pipeline import Pipeline
from ..world import WorldModel
from .common import (
    CHECKPOINT_HELP,
    DEFAULT_CHECKPOINT_S,
    check_out_dir,
    checkpoint_seconds,
    err,
    fail,
    load_config_or_exit,
    objects_table,
    out,
    say,
    terminate_as_interrupt,
)


def _progress_lines(source: JsonlSource, progress: Progress):
    task = progress.add_task(Path(source.name).name, total=source.size)
    for item in source:
        progress.update(task, completed=source.position)
        yield item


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
    checkpoint: float | None = typer.Option(
        f"{DEFAULT_CHECKPOINT_S:g}", "--checkpoint", metavar="N|off", parser=checkpoint_seconds,
        help=CHECKPOINT_HELP,
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print only errors."),
) -> None:
    """Replay a stream of features through the world model; write tracks.json and objects.json.

    A line that is not a valid message is reported with its line number and
    skipped; the replay goes on. A file with no valid message at all exits 2.
    Ctrl-C or SIGTERM stops the replay and writes the results so far (exit 130 or 143).
    """
    cfg = load_config_or_exit(config)
    try:
        wm = WorldModel.from_config(cfg)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    out_dir = out_dir or default_run_dir("track")
    try:
        with JsonlSource(input) as source:
            check_out_dir(out_dir)  # after the input is known to be readable
            big = source.size is not None and source.size > 1_000_000
            with terminate_as_interrupt() as signals, Progress(
                TextColumn("replaying {task.description}", markup=False),
                BarColumn(),
                TextColumn("{task.percentage:>3.0f}%"),
                TimeElapsedColumn(),
                console=err,
                transient=True,
                disable=not (err.is_terminal and big and not quiet),
            ) as progress:
                pipeline = Pipeline.for_stream(_progress_lines(source, progress), world=wm,
                                               report=say)
                stats = pipeline.write_to(out_dir, checkpoint_every=checkpoint,
                                          features=None).run()
            name = source.name
    except SourceError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(
            f"{out_dir}: cannot write output: {exc.strerror}; the files of the last "
            "complete write (if any) are intact"
        ) from None
    if stats.accepted == 0:
        raise fail(
            f"{name}: 0 of {stats.messages} lines were messages the world model accepted; "
            "nothing was tracked"
        )
    if stats.interrupted:
        say(f"interrupted: the results so far are in {out_dir}")
    objects = wm.objects()
    if not quiet:
        out.print(objects_table(objects, title=f"Objects after {name}"))
        out.print(
            f"{stats.summary()}; {len(wm.tracks())} tracks, "
            f"{len(objects)} objects -> {out_dir}/tracks.json, {out_dir}/objects.json",
            highlight=False,
            markup=False,
        )
        _say_tentative(wm)
    if stats.interrupted:
        raise typer.Exit(signals.exit_code)


def _say_tentative(wm: WorldModel) -> None:
    """Say so when features were tracked but no track counts yet (too few looks)."""
    counted = {t.id for t in wm.tracks()}
    tentative = [t for t in wm.tracks(include_tentative=True) if t.id not in counted]
    if not tentative:
        return
    by_type: dict[str, int] = {}
    for t in tentative:
        by_type[t.feature_type] = by_type.get(t.feature_type, 0) + 1
    need = {t: wm.config.feature_types[t].min_features for t in by_type}
    say(
        f"note: {len(tentative)} tentative track(s) not shown ("
        + ", ".join(f"{n} {t}: {need[t]} features needed" for t, n in by_type.items())
        + "): a track counts once it has min_features features (feature_types.<type>."
        "min_features); give more frames of the same place"
    )

