"""``victimfusion config show|check|migrate``."""

from __future__ import annotations

import sys
from pathlib import Path

import typer

from ..config import _read_yaml, check_named_files, config_warnings, migrate_mapping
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
            from ..runtime.detect_stage import validate_detector_settings

            validate_detector_settings(cfg)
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


@config_app.command("migrate")
def config_migrate(
    file: Path = typer.Argument(..., help="A config file of an earlier release."),
    output: Path | None = typer.Option(
        None, "--output", "-o", help="Write here instead of rewriting FILE (FILE.bak keeps it)."
    ),
) -> None:
    """Rewrite the old flat tracking keys of a config file into the new form.

    ``position_method`` (+ ``kalman_measurement_variance``) becomes
    ``position: {method: ...}``, ``probability_method`` (+ ``probability_clamp``)
    becomes ``probability: {method: ..., clamp: ...}``. The file is written as
    plain YAML (its comments are not kept; the original stays as FILE.bak when
    FILE is rewritten). Loading the new file gives the same config.
    """
    import yaml

    from ..runtime.files import atomic_write_text

    try:
        data = _read_yaml(file)
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise fail(f"{file}: the config must be a YAML mapping, got {type(data).__name__}")
        new, notes = migrate_mapping(data)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    if not notes:
        say(f"{file}: nothing to migrate")
        if output is None:
            return
    text = yaml.safe_dump(new, sort_keys=False, default_flow_style=None, width=100)
    target = output if output is not None else file
    if output is None:
        atomic_write_text(file.with_name(file.name + ".bak"), file.read_text("utf-8"))
    atomic_write_text(target, f"# migrated by victimfusion config migrate from {file.name}\n{text}")
    for note in notes:
        say(f"migrated: {note.replace(' is deprecated; write', ' ->')}")
    # the new file must load as the old one did
    load_config_or_exit(target)
    say(f"{target}: written ({len(notes)} key(s) migrated)")
