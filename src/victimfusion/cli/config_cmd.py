"""``victimfusion config show|check``."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from .common import load_config_or_exit, out

config_app = typer.Typer(help="Show or check a configuration file.", no_args_is_help=True)


@config_app.command("show")
def config_show(
    config: Path | None = typer.Option(
        None, "--config", "-c", help="A config file to merge onto the built-in default."
    ),
) -> None:
    """Print the effective configuration as YAML."""
    cfg = load_config_or_exit(config)
    sys.stdout.write(f"# effective config from {cfg.source}\n{cfg.to_yaml()}")


@config_app.command("check")
def config_check(
    file: Path = typer.Argument(..., help="The YAML config file to validate."),
) -> None:
    """Validate a config file; exit 2 with the error when it is invalid."""
    cfg = load_config_or_exit(file)
    out.print(
        f"{file}: ok ({len(cfg.feature_types)} feature types, {len(cfg.object_types)} object "
        f"types, {len(cfg.detectors)} detectors)",
        highlight=False,
        markup=False,
    )
