"""``victimfusion run`` and ``victimfusion evaluate``: the simulator (5.6) and chapter 6.

``run`` simulates a scenario faster than real time, feeds the stream through
the world model (with the occlusion test of the scenario's map, so tracks
behind walls are not counted unseen, 4.3), evaluates the result as in
chapter 6 and writes a run folder::

    features.jsonl     the FeatureBatch stream (replayable with `victimfusion track`)
    tracks.json        feature tracks at the end of the run
    objects.json       objects at the end of the run
    coverage.json      looks per 0.25 m cell and feature type (where each sensor type looked)
    ground_truth.json  objects, false features and per-feature labels of the simulator
    evaluation.json    detection rates, noise, position errors, track/object counts
    evaluation.md      the same as tables shaped like Tables 6.1-6.14
    report.html        one self-contained page: map, tracks, objects, tables
    map.yaml, map.pgm  the scenario's world as a map_server map
    run.mcap           the run for Foxglove: map, tf, track/object markers, objects
                       (thesis 5.5.4; needs the viz extra, --no-mcap skips it)
    config.yaml        the world model's config with that map, so that
                       `victimfusion track features.jsonl --config config.yaml`
                       gives the same tracks and objects

``evaluate`` re-evaluates a stored run folder.
"""

from __future__ import annotations

import itertools
import json
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import typer
import yaml
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table
from rich.text import Text

from ..config import PROFILES, Config, load_config
from ..errors import ScenarioError, VictimFusionError
from ..evaluation import evaluate_run, to_markdown
from ..geometry.grid import OccupancyGrid
from ..geometry.visibility import OcclusionTest
from ..output import default_run_dir
from ..runtime import (
    Input,
    Sink,
    atomic_write_json,
    atomic_write_text,
    jsonl_line,
    read_messages,
    run,
)
from ..runtime.pacing import paced
from ..world import Update, WorldModel
from .scenario import BUILTIN_SCENARIOS, Scenario, load_scenario
from .simulator import SimResult, make_caster, simulate
from .world import build_grid

__all__ = ["RunOutput", "evaluate_folder", "register", "run_scenario", "write_run"]

DEFAULT_SCENARIO = "moving-robot"


@dataclass
class RunOutput:
    """A finished run: the simulation, the world model documents and the evaluation."""

    sim: SimResult
    tracks: dict[str, Any]
    objects: dict[str, Any]
    evaluation: dict[str, Any]
    config: Config
    sim_seconds: float
    world_seconds: float


def run_scenario(
    scenario: Scenario,
    config: Config | None = None,
    seed: int | None = None,
    match_distance: float = 0.5,
    outlier_distance: float = 0.3,
    progress: Callable[[str, float, float], None] | None = None,
    sinks: Sequence[Sink] = (),
    rate: float | None = None,
) -> RunOutput:
    """Simulate ``scenario``, run the world model over the stream and evaluate.

    The world model gets ``OcclusionTest(GridRayCaster(grid, floor, ceiling))``
    of the scenario's map. ``progress(phase, done, total)`` is called with
    phase ``simulation`` (simulated seconds) and ``world model`` (messages).

    Args:
        sinks: More sinks of the loop (an MCAP writer, a Foxglove server, ...);
            the stream starts with the scenario's map as ``data["map"]``.
        rate: Feed the loop at ``rate`` x stream time (1.0 = real time, for a
            live view); None is as fast as possible. Only the wall-clock time
            changes, never the result.
    """
    config = config if config is not None else load_config()
    t0 = time.perf_counter()
    sim = simulate(
        scenario,
        seed=seed,
        config=config,
        progress=None if progress is None else (lambda t, d: progress("simulation", t, d)),
    )
    t1 = time.perf_counter()
    wm = WorldModel(config, occlusion=OcclusionTest(make_caster(scenario, sim.grid)))
    problems: list[str] = []
    loop_sinks = [] if progress is None else [_Progress(progress, len(sim.messages))]
    loop_sinks.extend(sinks)
    source: Iterable[Input] = itertools.chain(
        [Input(f"{scenario.name} map", data={"map": sim.grid})], simulator_inputs(sim)
    )
    if rate is not None:
        source = paced(source, rate)
    run(source, wm, loop_sinks, report=problems.append)
    if problems:  # the simulator made a message the world model rejects: a bug, not input
        raise VictimFusionError(f"simulated stream rejected: {problems[0]}")
    tracks, objects = wm.tracks_document(), wm.objects_document()
    t2 = time.perf_counter()
    evaluation = evaluate_run(
        sim.messages, sim.ground_truth, tracks, objects, config, match_distance, outlier_distance
    )
    return RunOutput(sim, tracks, objects, evaluation, config, t1 - t0, t2 - t1)


def check_scenario_probabilities(scenario: Scenario, config: Config) -> None:
    """Check before simulating that the world model accepts the sensors' P_seen/P_unseen.

    Raises:
        ScenarioError: a sensor's probability lies outside the config's
            ``messages.probability_band``.
    """
    lo, hi = config.messages.probability_band
    for r, robot in enumerate(scenario.robots):
        for k, sensor in enumerate(robot.sensors):
            for detector in sensor.detectors:
                for name, p in zip(("p_seen", "p_unseen"), sensor.probabilities(detector),
                                   strict=True):
                    if not lo <= p <= hi:
                        raise ScenarioError(
                            f"{scenario.source}: robots.{r}.sensors.{k} ({sensor.name}): {name} "
                            f"of {detector} = {p}: outside the band [{lo}, {hi}] the world "
                            "model accepts (messages.probability_band of the config)"
                        )


def simulator_inputs(sim: SimResult) -> Iterator[Input]:
    """The simulated stream as runtime inputs (``<scenario>@<stamp>s``)."""
    name = sim.scenario.name
    for message in sim.messages:
        yield Input(f"{name}@{message['stamp']:.3f}s", message=message)


class _Progress(Sink):
    def __init__(self, progress: Callable[[str, float, float], None], total: int) -> None:
        self.progress, self.total, self.done = progress, total, 0

    def update(self, item: Input | None, update: Update) -> None:
        if item is None:
            return
        self.done += 1
        if self.done % 200 == 0 or self.done == self.total:
            self.progress("world model", self.done, self.total)


def replay_config(config: Config, scenario: Scenario) -> dict[str, Any]:
    """The config document of a run folder: ``config`` with the saved map as ``map``."""
    data = config.model_dump(mode="json")
    data["inherit"] = False
    data["map"] = {
        "file": "map.yaml",
        "kind": "grid",
        "floor": scenario.map.floor,
        "ceiling": scenario.map.ceiling,
        "unknown_occludes": False,
    }
    return data


def write_run(run: RunOutput, out_dir: Path) -> dict[str, Path]:
    """Write a run folder (see the module docstring); returns the files by name."""
    from ..report import render_report

    out_dir.mkdir(parents=True, exist_ok=True)
    files = {
        n: out_dir / n
        for n in (
            "features.jsonl",
            "tracks.json",
            "objects.json",
            "coverage.json",
            "ground_truth.json",
            "evaluation.json",
            "evaluation.md",
            "report.html",
            "map.yaml",
            "config.yaml",
        )
    }
    atomic_write_text(
        files["features.jsonl"],
        "".join(jsonl_line(m) for m in run.sim.messages),
    )
    atomic_write_json(files["tracks.json"], run.tracks)
    atomic_write_json(files["objects.json"], run.objects)
    coverage = run_coverage(run)
    atomic_write_json(files["coverage.json"], coverage)
    atomic_write_json(files["ground_truth.json"], run.sim.ground_truth)
    atomic_write_json(files["evaluation.json"], run.evaluation)
    atomic_write_text(files["evaluation.md"], to_markdown(run.evaluation))
    run.sim.grid.save(files["map.yaml"])
    atomic_write_text(
        files["config.yaml"],
        "# The world model's config of this run; its map is the scenario's world.\n"
        + yaml.safe_dump(replay_config(run.config, run.sim.scenario), sort_keys=False),
    )
    atomic_write_text(
        files["report.html"],
        render_report(
            run.sim.grid,
            run.sim.ground_truth,
            run.tracks,
            run.objects,
            run.evaluation,
            run.config,
            coverage=coverage,
        ),
    )
    return files


def run_coverage(run: RunOutput) -> dict[str, Any]:
    """``coverage.json`` of a run: the looks per cell over the scenario's map (coverage.py)."""
    from ..coverage import coverage_map

    grid = run.sim.grid
    x, y, _ = grid.origin
    rows, cols = grid.data.shape
    bounds = (x, y, x + cols * grid.resolution, y + rows * grid.resolution)
    occlusion = OcclusionTest(make_caster(run.sim.scenario, grid))
    return coverage_map(run.sim.messages, bounds, occlusion)


def evaluate_folder(
    run_dir: Path,
    scenario: Scenario | None = None,
    config: Config | None = None,
    match_distance: float = 0.5,
    outlier_distance: float = 0.3,
) -> tuple[dict[str, Any], OccupancyGrid | None, dict[str, Any]]:
    """Evaluate a stored run: its features.jsonl, tracks.json and objects.json.

    The ground truth is ``ground_truth.json`` if the folder has one, else the
    ``scenario`` re-simulated with the seed of the run (``--seed`` of
    ``run``; the scenario's own seed when the folder does not say).

    Returns:
        (evaluation, grid or None, ground truth).

    Raises:
        VictimFusionError: a file is missing or invalid (a ScenarioError or MessageError).
    """
    config = config if config is not None else load_config()
    for name in ("features.jsonl", "tracks.json", "objects.json"):
        if not (run_dir / name).is_file():
            raise VictimFusionError(f"{run_dir}: no {name}; is this the folder of a run?")
    messages = read_messages(run_dir / "features.jsonl")
    if not messages:
        raise VictimFusionError(
            f"{run_dir / 'features.jsonl'}: holds no message; nothing to evaluate"
        )
    tracks = _read_document(run_dir / "tracks.json", ("tracks",))
    objects = _read_document(run_dir / "objects.json", ("objects",))
    gt_path = run_dir / "ground_truth.json"
    grid = None
    if gt_path.is_file():
        truth = _read_document(gt_path, ("feature_types", "objects"))
        truth.setdefault("frames", [])  # without frames there are no detection rates
        for i, obj in enumerate(truth["objects"]):
            if not isinstance(obj, dict) or not {"name", "type", "position"} <= set(obj):
                raise VictimFusionError(
                    f"{gt_path}: objects.{i} needs name, type and position, got {obj!r:.80}"
                )
            obj.setdefault("index", i)
            obj.setdefault("features", [])
        if scenario is not None:
            grid = build_grid(scenario.map, scenario.base_dir, scenario.source)
    elif scenario is not None:
        seed = _stored_seed(run_dir)
        sim = simulate(scenario, seed=seed, config=config)
        truth, grid = sim.ground_truth, sim.grid
    else:
        raise VictimFusionError(
            f"{run_dir}: no ground_truth.json; name the scenario to re-simulate"
        )
    evaluation = evaluate_run(
        messages, truth, tracks, objects, config, match_distance, outlier_distance
    )
    return evaluation, grid, truth


def _read_document(path: Path, keys: tuple[str, ...]) -> dict[str, Any]:
    """A JSON document of a run folder, with the keys the evaluation needs."""
    try:
        document = json.loads(path.read_text("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise VictimFusionError(f"{path}: cannot be read as JSON: {exc}") from None
    if not isinstance(document, dict):
        raise VictimFusionError(f"{path}: must be a JSON object")
    missing = [k for k in keys if k not in document]
    if missing:
        raise VictimFusionError(f"{path}: lacks {', '.join(missing)}")
    return document


def _stored_seed(run_dir: Path) -> int | None:
    ev = run_dir / "evaluation.json"
    if ev.is_file():
        try:
            return json.loads(ev.read_text("utf-8")).get("seed")
        except (OSError, json.JSONDecodeError):
            return None
    return None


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
        f"{v['duplicate_victims']} duplicates; {v['found_victims']}/{v['true_victims']} found "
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


def register(app: typer.Typer) -> None:
    """Add ``run`` and ``evaluate`` to the ``victimfusion`` command line."""
    # imported here: victimfusion.cli imports this module while it registers its commands
    from ..cli import viz
    from ..cli.common import check_out_dir, err, fail, out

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

    @app.command("run")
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
            from ..cli.console_cmd import console_options, serve_scenario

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
                unit = "s simulated" if phase == "simulation" else "batches"
                bar.update(
                    tasks[phase],
                    completed=done,
                    total=max(total, 1e-9),
                    done=f"{done:.0f}/{total:.0f} {unit}",
                )

            try:
                if sensor_level:
                    from .sensor_run import run_sensor_scenario

                    run = run_sensor_scenario(
                        sc, cfg, seed, match_distance, progress=progress, bag_dir=write_bag,
                        sinks=sinks, rate=rate,
                    )
                else:
                    run = run_scenario(
                        sc, cfg, seed, match_distance, progress=progress, sinks=sinks, rate=rate
                    )
            except VictimFusionError as exc:  # also the live view's ServerError (port taken)
                raise fail(str(exc)) from None
        try:
            files = write_run(run, target)
        except (OSError, VictimFusionError) as exc:
            raise fail(f"{target}: cannot write the run: {exc}") from None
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
        viz.finish_scene(sinks, note=lambda line: err.print(line, markup=False))

    sim_app = typer.Typer(help="The simulator's own tools (thesis 5.6 and beyond).")
    app.add_typer(sim_app, name="sim")

    @sim_app.command("generate")
    def generate_command(
        seed: int = typer.Option(..., "--seed", min=0, max=2**31, help="The arena's seed."),
        out_file: Path | None = typer.Option(
            None, "--out", "-o", help="Scenario YAML to write (default: print it)."
        ),
    ) -> None:
        """Generate a random arena (rooms, victims, holes, QR sheets, decoys) as a scenario."""
        from .generate import generate_mapping

        text = (
            f"# victimfusion sim generate --seed {seed}\n"
            + yaml.safe_dump(generate_mapping(seed), sort_keys=False, width=100)
        )
        if out_file is None:
            typer.echo(text, nl=False)
            return
        try:
            out_file.write_text(text, encoding="utf-8")
        except OSError as exc:
            raise fail(f"{out_file}: cannot write: {exc.strerror}") from None
        err.print(f"{out_file}: arena {seed}; run it with `victimfusion run {out_file}`")

    @app.command("evaluate")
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

            tracks = json.loads((run_dir / "tracks.json").read_text("utf-8"))
            objects = json.loads((run_dir / "objects.json").read_text("utf-8"))
            coverage = None
            if (run_dir / "coverage.json").is_file():
                coverage = _read_document(run_dir / "coverage.json", ("looks", "shape"))
            atomic_write_text(
                run_dir / "report.html",
                render_report(grid, truth, tracks, objects, evaluation, cfg, coverage=coverage),
            )
        if not quiet:
            out.print(to_markdown(evaluation), markup=False, highlight=False)
