"""The ``victimfusion`` command line: one module per command group.

victimfusion track [INPUT.jsonl|-] [--out DIR] [--config FILE]   (track.py)
victimfusion replay RECORDING [--out DIR] [--config FILE]        (replay.py)
victimfusion detect [--color IMG] [--depth IMG] [--thermal IMG]  (detect.py)
victimfusion config show|check                                   (config_cmd.py)
victimfusion live|node|nodes, victimfusion detector start|stop    (bus.py)
victimfusion run [SCENARIO], victimfusion evaluate --run DIR     (victimfusion.sim.commands)
victimfusion console [SOURCE] [--resume DIR], export RUN_DIR     (console_cmd.py)
"""

from __future__ import annotations

import typer

from .bus import detector_app, live, node, nodes
from .config_cmd import config_app
from .console_cmd import console, export
from .detect import detect
from .replay import replay
from .track import track

app = typer.Typer(
    help="Victim detection for search-and-rescue robots (feature tracking, fusion, "
    "classification, verification).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
app.add_typer(config_app, name="config")
app.command()(track)
app.command()(replay)
app.command()(detect)
app.command()(console)
app.command()(export)
app.command()(live)
app.command()(node)
app.command()(nodes)
app.add_typer(detector_app, name="detector")


def _register_subsystem_commands() -> None:
    """Commands that live beside their subsystem: run, evaluate, sim generate (sim), learn."""
    from ..learn import register as register_learn
    from ..sim.commands import register as register_sim

    register_sim(app)
    register_learn(app)


_register_subsystem_commands()


def main() -> None:  # pragma: no cover - the console script
    app()
