"""``victimfusion config show|check``."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ..config import check_named_files, config_warnings
from ..errors import VictimFusionError
from .common import fail, load_config_or_exit, out, say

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
    """Validate a config file; exit 2 with the error when it is invalid.

    Also checks that the files it names exist (the map, the detectors' cascades,
    which are loaded), and warns about settings that can never report a victim
    or never delete a track.
    """
    cfg = load_config_or_exit(file)
    try:
        check_named_files(cfg)
        if cfg.detectors:
            from ..detectors.run import build_detectors

            build_detectors(cfg.detectors, source=cfg.source)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    for warning in config_warnings(cfg):
        say(f"warning: {warning}")
    out.print(
        f"{file}: ok ({len(cfg.feature_types)} feature types, {len(cfg.object_types)} object "
        f"types, {len(cfg.detectors)} detectors)",
        highlight=False,
        markup=False,
    )
