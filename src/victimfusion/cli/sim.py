"""``victimfusion run``, ``evaluate`` and ``sim generate``: the simulator (5.6) and chapter 6.

The simulation, the world model and the evaluation are in
:mod:`victimfusion.sim.runs`; this module is their command line.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
import yaml
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from ..config import PROFILES, Config, load_config
from ..errors import VictimFusionError
from ..evaluation import to_markdown
from ..geometry.grid import OccupancyGrid
from ..output import default_run_dir
from ..runtime import atomic_write_json, atomic_write_text
from ..runtime.files import read_result_set
from ..sim.runs import (
    DEFAULT_SCENARIO,
    check_scenario_probabilities,
    evaluate_folder,
    read_document,
    run_scenario,
    write_run,
)
from ..sim.scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
from . import viz
from .common import check_out_dir, err, fail, out, terminate_as_interrupt

__all__ = ["evaluate_command", "run_command", "sim_app"]


def _default_out(scenario: Scenario) -> Path:
    return default_run_dir(scenario.name)


def _victim_line(evaluation: dict[str, Any]) -> str:
    """The rescue team's count first: false victims and missed victims."""
    v = evaluation["victims"]
    missed = ", ".join(
        m["name"] + ("" if m["detectable"] else " never detectable") for m in v["missed"]
    )
    false = ", ".join(v["false_victim_ids"])
    return (
        f"[bold]{v['false_victims']} false victims[/]{f' ({false})' if false else ''}, "
        f"[bold]{v['missed_detectable_victims']} missed detectable victims[/]"
        f" ({v['missed_victims']} missed{': ' + missed if missed else ''}), "
        f"{v['duplicate_victims']} duplicates; {v['found_victims']}/{v['true_victims']} found; "
        f"{v.get('possible_victims', 0)} possible victims beside the victims "
        f"({v.get('false_possible_victims', 0)} at no victim) "
        f"(profile {evaluation.get('profile')})"
    )


def _result_table(run_objects: list[dict[str, Any]], evaluation: dict[str, Any]) -> Table:
    # Names come from the user's scenario: cells are Text, never read as markup.
    table = Table(title="Objects found vs ground truth", title_justify="left")
    for col in ("ground truth", "true type", "found", "found type", "error [m]"):
        table.add_column(col)
    found_ids = set()
    for e in evaluation["position_errors"]:
        if e["found"] is None:
            table.add_row(Text(e["object"]), Text(e["type"]), Text("missing", "red"), "", "")
            continue
        found_ids.add(e["found"])
        style = "green" if e["found_type"] == e["type"] else "yellow"
        table.add_row(
            Text(e["object"]),
            Text(e["type"]),
            Text(e["found"]),
            Text(e["found_type"], style),
            f"{e['distance']:.3f}",
        )
    false_victims = set(evaluation["victims"]["false_victim_ids"])
    for o in run_objects:
        if o["id"] in false_victims:
            table.add_row(Text("FALSE VICTIM", "bold red"), "", Text(o["id"]), Text(o["type"]), "")
        elif o["id"] not in found_ids:
            table.add_row(Text("none (false)", "red"), "", Text(o["id"]), Text(o["type"]), "")
    return table




def scenario_or_exit(name: str) -> Scenario:
    try:
        return load_scenario(name)
    except VictimFusionError as exc:
        raise fail(f"ScenarioError: {exc}") from None

def config_or_exit(path: Path | None, profile: str | None = None) -> Config:
    try:
        return load_config(path, profile=profile)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None

def run_command(
    scenario: str = typer.Argument(
        DEFAULT_SCENARIO,
        metavar="[SCENARIO]",
        help=f"A built-in scenario ({', '.join(BUILTIN_SCENARIOS)}) or a scenario YAML file.",
    ),
    config: Path | None = typer.Option(None, "--config", "-c", help="YAML config file."),
    profile: str | None = typer.Option(
        None,
        "--profile",
        help=f"Bundled profile ({', '.join(PROFILES)}); default: the config's, else default.",
    ),
    out_dir: Path | None = typer.Option(
        None, "--out", "-o", help="Output folder (default: runs/<scenario>-<time>)."
    ),
    seed: int | None = typer.Option(
        None, "--seed", min=0, help="Random seed (default: the scenario's)."
    ),
    match_distance: float = typer.Option(
        0.5,
        "--match-distance",
        min=0.0,
        max=1e3,
        help="Metres within which tracks/objects match.",
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No table, only errors."),
    mcap: Path | None = viz.MCAP_OPTION,
    no_mcap: bool = viz.NO_MCAP_OPTION,
    foxglove: bool = viz.FOXGLOVE_OPTION,
    foxglove_host: str = viz.FOXGLOVE_HOST_OPTION,
    foxglove_port: int = viz.FOXGLOVE_PORT_OPTION,
    foxglove_keep: bool = viz.FOXGLOVE_KEEP_OPTION,
    rate: float | None = viz.RATE_OPTION,
    console: bool = typer.Option(
        False, "--console", help="Serve the operator's web page while the run goes on "
        "(at --rate, default 1 = real time; see `victimfusion console`)."
    ),
    host: str = typer.Option("127.0.0.1", "--host", help="With --console: address."),
    port: int = typer.Option(8080, "--port", min=0, max=65535, help="With --console: port."),
    public_read: bool = typer.Option(False, "--public-read", help="With --console."),
    sensor_level: bool = typer.Option(
        False,
        "--sensor-level",
        help="Render the scenario's 3D arena (colour, depth, thermal) and run the real "
        "detectors on the frames instead of simulating features.",
    ),
    write_bag: Path | None = typer.Option(
        None,
        "--write-bag",
        help="With --sensor-level: also write the rendered stream as a ROS 2 bag "
        "(Image, CameraInfo, tf) to this folder (needs victimfusion[ros]).",
    ),
) -> None:
    """Simulate a scenario (thesis 5.6), run the world model and evaluate it (chapter 6).

    The run folder gets run.mcap for Foxglove (thesis 5.5.4) unless --no-mcap;
    --foxglove shows the run live, --rate 1 at real speed. --sensor-level renders
    the arena and runs the real detectors on the frames.
    """
    if write_bag is not None and not sensor_level:
        raise fail("--write-bag needs --sensor-level (only rendered frames make a bag)")
    if console:
        if sensor_level:
            raise fail("--console runs the feature-level simulator; drop --sensor-level")
        from .console_cmd import console_options, serve_scenario

        options = console_options(host, port, public_read, 1.0 if rate is None else rate)
        return serve_scenario(scenario, config, out_dir, seed, options)
    sc = scenario_or_exit(scenario)
    cfg = config_or_exit(config, profile)
    try:
        check_scenario_probabilities(sc, cfg)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    target = out_dir or _default_out(sc)
    check_out_dir(target)  # before the simulation, not after it
    options = viz.VizOptions(
        mcap, no_mcap, foxglove, foxglove_host, foxglove_port, foxglove_keep
    )
    sinks = viz.scene_sinks(options, target, note=lambda line: err.print(line, markup=False))
    with Progress(
        TextColumn("{task.description}", markup=False, style="bold"),
        BarColumn(),
        TextColumn("{task.fields[done]}"),
        TimeElapsedColumn(),
        console=err,
        disable=quiet,
        transient=False,
    ) as bar:
        tasks: dict[str, Any] = {}

        def progress(phase: str, done: float, total: float) -> None:
            if phase not in tasks:
                name = f"{phase} ({sc.name})" if phase == "simulation" else phase
                tasks[phase] = bar.add_task(name, total=max(total, 1e-9), done="")
                if not err.is_terminal and not quiet:  # a log has no bar: say each phase
                    err.print(f"{name}: under way", markup=False, highlight=False)
            unit = "s simulated" if phase == "simulation" else "batches"
            bar.update(
                tasks[phase],
                completed=done,
                total=max(total, 1e-9),
                done=f"{done:.0f}/{total:.0f} {unit}",
            )

        # SIGINT/SIGTERM only set a flag that the simulator and the loop poll: the
        # run stops there and what was done is written (exit 130/143), also when the
        # signal comes while the files are written.
        with terminate_as_interrupt(raise_interrupt=False) as signals:
            try:
                if sensor_level:
                    from ..sim.sensor_run import run_sensor_scenario

                    run = run_sensor_scenario(
                        sc, cfg, seed, match_distance, progress=progress, bag_dir=write_bag,
                        sinks=sinks, rate=rate, should_stop=signals,
                    )
                else:
                    run = run_scenario(
                        sc, cfg, seed, match_distance, progress=progress, sinks=sinks,
                        rate=rate, should_stop=signals,
                    )
            except VictimFusionError as exc:  # also the live view's ServerError (port taken)
                raise fail(str(exc)) from None
            try:
                files = write_run(run, target)
            except (OSError, VictimFusionError) as exc:
                raise fail(f"{target}: cannot write the run: {exc}") from None
    if run.interrupted or signals():
        err.print(f"interrupted: the run up to {run.sim.ground_truth['duration']:.1f} s "
                  f"of stream is in {target}", markup=False, highlight=False)
    written = sorted(p.name for p in (*files.values(), *viz.written_files(sinks)))
    if not quiet:
        out.print(_victim_line(run.evaluation), highlight=False)
        out.print(_result_table(run.objects["objects"], run.evaluation))
        duration = run.sim.ground_truth["duration"]
        speed = duration / max(run.sim_seconds + run.world_seconds, 1e-9)
        out.print(
            f"{len(run.sim.messages)} batches, {duration:.1f} s simulated in "
            f"{run.sim_seconds + run.world_seconds:.2f} s ({speed:.0f}x real time); "
            f"{len(run.tracks['tracks'])} tracks, {len(run.objects['objects'])} objects "
            f"-> {target}/ ({', '.join(written)})",
            highlight=False,
            markup=False,
        )
    if signals():  # a stopped run does not keep serving (--foxglove-keep)
        raise typer.Exit(signals.exit_code)
    viz.finish_scene(sinks, note=lambda line: err.print(line, markup=False))

sim_app = typer.Typer(help="The simulator's own tools (thesis 5.6 and beyond).",
                      no_args_is_help=True)

@sim_app.command("generate")
def generate_command(
    seed: int = typer.Option(..., "--seed", min=0, max=2**31, help="The arena's seed."),
    out_file: Path | None = typer.Option(
        None, "--out", "-o", help="Scenario YAML to write (default: print it)."
    ),
    site: bool = typer.Option(
        False,
        "--site",
        help="A site of unseen kind instead (sim/sites.py: rubble, rooms, held-out corridors; "
        "silent, calling, trapped, crawling, child victims; hot decoys; two robots). "
        "Seeds from 1000 on are held out of tuning.",
    ),
) -> None:
    """Generate a random arena (rooms, victims, holes, QR sheets, decoys) as a scenario."""
    from ..sim.generate import generate_mapping

    if site:
        from ..sim.sites import site_mapping

        mapping = site_mapping(seed)
        family, held_out = mapping.pop("family"), mapping.pop("held_out")
        head = (
            f"# victimfusion sim generate --site --seed {seed}: family {family}"
            f"{' (held out)' if held_out else ''}; needs the default profile\n"
        )
    else:
        mapping = generate_mapping(seed)
        head = f"# victimfusion sim generate --seed {seed}\n"
    text = head + yaml.safe_dump(mapping, sort_keys=False, width=100)
    if out_file is None:
        typer.echo(text, nl=False)
        return
    try:
        out_file.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise fail(f"{out_file}: cannot write: {exc.strerror}") from None
    err.print(f"{out_file}: arena {seed}; run it with `victimfusion run {out_file}`")

def evaluate_command(
    run_dir: Path = typer.Option(..., "--run", help="The folder of a run."),
    scenario: str | None = typer.Option(
        None,
        "--scenario",
        help="The scenario of the run (built-in name or YAML file); "
        "needed when the folder has no ground_truth.json.",
    ),
    config: Path | None = typer.Option(None, "--config", "-c", help="YAML config file."),
    match_distance: float = typer.Option(0.5, "--match-distance", min=0.0, max=1e3),
    quiet: bool = typer.Option(False, "--quiet", "-q"),
) -> None:
    """Evaluate a stored run (chapter 6); write evaluation.json/.md and report.html."""
    sc = scenario_or_exit(scenario) if scenario is not None else None
    cfg = config_or_exit(config)
    try:
        evaluation, grid, truth = evaluate_folder(run_dir, sc, cfg, match_distance)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    try:
        atomic_write_json(run_dir / "evaluation.json", evaluation)
        atomic_write_text(run_dir / "evaluation.md", to_markdown(evaluation))
    except OSError as exc:
        raise fail(f"{run_dir}: cannot write the evaluation: {exc.strerror}") from None
    if grid is None and (run_dir / "map.yaml").is_file():
        grid = OccupancyGrid.load(run_dir / "map.yaml")
    if grid is not None:
        from ..report import render_report

        results = read_result_set(run_dir)  # the set evaluate_folder read
        tracks, objects = results["tracks"], results["objects"]
        coverage = None
        if (run_dir / "coverage.json").is_file():
            coverage = read_document(run_dir / "coverage.json", ("looks", "shape"))
        atomic_write_text(
            run_dir / "report.html",
            render_report(grid, truth, tracks, objects, evaluation, cfg, coverage=coverage),
        )
    if not quiet:
        out.print(to_markdown(evaluation), markup=False, highlight=False)
