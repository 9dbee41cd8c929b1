"""The ``victimfusion`` command line: one module per command group.

victimfusion track [INPUT.jsonl|-] [--out DIR] [--config FILE]   (track.py)
victimfusion replay RECORDING [--out DIR] [--config FILE]        (replay.py)
victimfusion detect [--color IMG] [--depth IMG] [--thermal IMG]  (detect.py)
victimfusion config show|check                                   (config_cmd.py)
victimfusion live|node|nodes, victimfusion detector start|stop    (bus.py)
victimfusion run [SCENARIO], evaluate --run DIR, sim generate    (sim.py)
victimfusion learn RUN_DIR...                                    (learn_cmd.py)
victimfusion console [SOURCE] [--resume DIR], export RUN_DIR     (console_cmd.py)
victimfusion demo [DIR]                                          (demo.py)
"""

from __future__ import annotations

import typer

from .bus import detector_app, live, node, nodes
from .config_cmd import config_app
from .console_cmd import console, export
from .demo import demo
from .detect import detect
from .learn_cmd import learn
from .replay import replay
from .sim import evaluate_command, run_command, sim_app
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
app.command("run")(run_command)
app.command("evaluate")(evaluate_command)
app.add_typer(sim_app, name="sim")
app.command()(learn)
app.command()(demo)


def _version(value: bool) -> None:
    if value:
        from .. import __version__

        typer.echo(f"victimfusion {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Victim detection for search-and-rescue robots."""




def main() -> None:  # pragma: no cover - the console script
    app()
