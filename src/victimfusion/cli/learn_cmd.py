"""``victimfusion learn``: the contrary-evidence classifier's rates from labelled runs."""

from __future__ import annotations

from pathlib import Path

import typer
import yaml

from ..errors import VictimFusionError
from ..learn import learn_rates
from ..output import atomic_write_text
from .common import err, fail, load_config_or_exit


def learn(
    run_dirs: list[Path] = typer.Argument(..., metavar="RUN_DIR...", help="Run folders."),
    config: Path | None = typer.Option(None, "--config", "-c", help="YAML config file."),
    out_file: Path | None = typer.Option(
        None, "--out", "-o", help="Config fragment to write (default: print it)."
    ),
) -> None:
    """Estimate the rates of the contrary-evidence classifier from labelled runs."""
    cfg = load_config_or_exit(config)

    def progress(i: int, n: int, run_dir: Path) -> None:
        err.print(f"learn: reading run {i + 1}/{n}: {run_dir}", highlight=False, markup=False)

    try:
        fragment = learn_rates(run_dirs, cfg, progress=progress)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    text = (
        f"# victimfusion learn: rates of eq. E1 from {len(run_dirs)} labelled run(s)\n"
        + yaml.safe_dump(fragment, sort_keys=False)
    )
    if out_file is None:
        typer.echo(text, nl=False)
        return
    try:
        atomic_write_text(out_file, text)
    except OSError as exc:
        raise fail(f"{out_file}: cannot write: {exc.strerror}") from None
    err.print(f"rates of {len(run_dirs)} run(s) -> {out_file}", highlight=False, markup=False)
