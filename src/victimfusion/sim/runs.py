"""Simulated runs end to end: simulate (5.6), track and fuse, evaluate (chapter 6), write.

:func:`run_scenario` simulates a scenario faster than real time, feeds the stream through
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

:func:`evaluate_folder` re-evaluates a stored run folder. The commands (``victimfusion
run``, ``evaluate``) are in :mod:`victimfusion.cli.sim`.
"""

from __future__ import annotations

import itertools
import json
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from ..config import Config, load_config
from ..errors import ScenarioError, VictimFusionError
from ..evaluation import evaluate_run, to_markdown
from ..evaluation.trajectory import evaluate_moving
from ..geometry.grid import OccupancyGrid
from ..geometry.visibility import OcclusionTest
from ..output import save_map
from ..runtime import (
    Input,
    RunStats,
    Sink,
    atomic_write_json,
    atomic_write_text,
    jsonl_line,
    read_messages,
    read_result_set,
    write_result_set,
)
from ..runtime.pipeline import MapUpdate, Pipeline
from ..world import Update, WorldModel
from .motion import MovingRecorder
from .scenario import Scenario
from .simulator import SimResult, make_caster, simulate
from .world import build_grid

__all__ = [
    "DEFAULT_SCENARIO",
    "RunOutput",
    "check_scenario_probabilities",
    "evaluate_folder",
    "read_document",
    "run_scenario",
    "simulator_inputs",
    "stopped_at",
    "write_run",
]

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
    interrupted: bool = False


def run_scenario(
    scenario: Scenario,
    config: Config | None = None,
    seed: int | None = None,
    match_distance: float = 0.5,
    outlier_distance: float = 0.3,
    progress: Callable[[str, float, float], None] | None = None,
    sinks: Sequence[Sink] = (),
    rate: float | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> RunOutput:
    """Simulate ``scenario``, run the world model over the stream and evaluate.

    The world model gets ``OcclusionTest(GridRayCaster(grid, floor, ceiling))``
    of the scenario's map. ``progress(phase, done, total)`` is called with
    phase ``simulation`` (simulated seconds) and ``world model`` (messages).

    Args:
        sinks: More sinks of the loop (an MCAP writer, a Foxglove server, ...);
            the stream starts with the scenario's map as a ``MapUpdate`` event.
        rate: Feed the loop at ``rate`` x stream time (1.0 = real time, for a
            live view); None is as fast as possible. Only the wall-clock time
            changes, never the result.
        should_stop: Polled during the simulation and after each message (a
            signal): True stops the run there; the result (``interrupted``) is
            the stream up to the last message the world model took, so the
            run folder stays consistent (see :func:`stopped_at`).
    """
    config = config if config is not None else load_config()
    t0 = time.perf_counter()
    sim = simulate(
        scenario,
        seed=seed,
        config=config,
        progress=None if progress is None else (lambda t, d: progress("simulation", t, d)),
        should_stop=should_stop,
    )
    t1 = time.perf_counter()
    loop_sinks: list[Sink] = [] if progress is None else [_Progress(progress, len(sim.messages))]
    moving = None
    if any(o.motion is not None and o.motion.moves for o in scenario.objects):
        moving = MovingRecorder(sim.ground_truth["frames"])  # judged by trajectory (7.1)
        loop_sinks.append(moving)
    wm, stats = world_run(scenario, sim.grid, simulator_inputs(sim), config,
                          [*loop_sinks, *sinks], rate, should_stop, what="simulated")
    if stats.interrupted:
        sim = stopped_at(sim, stats.messages)
    tracks, objects = wm.tracks_document(), wm.objects_document()
    t2 = time.perf_counter()
    evaluation = evaluate_run(
        sim.messages, sim.ground_truth, tracks, objects, config, match_distance, outlier_distance
    )
    if moving is not None:
        evaluation["moving"] = evaluate_moving(
            sim.ground_truth,
            moving.history,
            moving.features,
            match_distance,
            min(t.min_features for t in config.feature_types.values()),
        )
    return RunOutput(sim, tracks, objects, evaluation, config, t1 - t0, t2 - t1,
                     interrupted=stats.interrupted)


def stopped_at(sim: SimResult, n_messages: int) -> SimResult:
    """The simulation cut to its first ``n_messages`` (those the world model took).

    The ground truth keeps the frames of those messages and its ``duration``
    ends at the last one's stamp, so features.jsonl, tracks, objects and the
    evaluation of an interrupted run describe the same stream.
    """
    messages = sim.messages[:n_messages]
    truth = dict(sim.ground_truth)
    truth["frames"] = [f for f in truth.get("frames", ()) if f.get("line", 0) < n_messages]
    truth["duration"] = float(messages[-1]["stamp"]) if messages else 0.0
    truth["interrupted"] = True
    return replace(sim, messages=messages, ground_truth=truth)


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


def scenario_source(scenario: Scenario, grid: OccupancyGrid, inputs: Iterable[Input]
                    ) -> Iterable[Input]:
    """A simulated stream for the loop: the map first (for the sinks), then ``inputs``."""
    return itertools.chain([Input(f"{scenario.name} map", events=(MapUpdate(grid),))], inputs)


def world_run(
    scenario: Scenario,
    grid: OccupancyGrid,
    inputs: Iterable[Input],
    config: Config,
    sinks: Sequence[Sink],
    rate: float | None,
    should_stop: Callable[[], bool] | None,
    what: str,
    warnings_reject: bool = True,
) -> tuple[WorldModel, RunStats]:
    """The world-model half of a simulated run (both simulators): the scenario's map first,
    then ``inputs`` at ``rate``, into a world model with the map's occlusion test (4.3).

    Args:
        what: How the stream is named in the error (``simulated``, ``rendered``).
        warnings_reject: A warning of the world model is a rejection too (the
            feature-level simulator makes exact messages); else only a skipped input.

    Raises:
        VictimFusionError: the world model rejected a message of the stream (a bug, not
            input: the simulator made it).
    """
    world = WorldModel(config, occlusion=OcclusionTest(make_caster(scenario, grid)))
    problems: list[str] = []
    pipeline = Pipeline.for_stream(scenario_source(scenario, grid, inputs), world=world,
                                   sinks=list(sinks), rate=rate, report=problems.append,
                                   should_stop=should_stop)
    stats = pipeline.run()
    rejected = problems if warnings_reject else [p for p in problems if ": skipped:" in p]
    if rejected:
        raise VictimFusionError(f"{what} stream rejected: {rejected[0]}")
    return world, stats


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
    document = config.model_dump(mode="json")
    document["inherit"] = False
    document["map"] = {
        "file": "map.yaml",
        "kind": "grid",
        "floor": scenario.map.floor,
        "ceiling": scenario.map.ceiling,
        "unknown_occludes": False,
    }
    return document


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
    # tracks.json + objects.json (+ manifest.json) as one set: never mixed from two writes
    write_result_set(out_dir, run.tracks, run.objects, len(run.sim.messages))
    coverage = run_coverage(run)
    atomic_write_json(files["coverage.json"], coverage)
    atomic_write_json(files["ground_truth.json"], run.sim.ground_truth)
    atomic_write_json(files["evaluation.json"], run.evaluation)
    atomic_write_text(files["evaluation.md"], to_markdown(run.evaluation))
    save_map(run.sim.grid, out_dir)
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
    if not (run_dir / "features.jsonl").is_file():
        raise VictimFusionError(f"{run_dir}: no features.jsonl; is this the folder of a run?")
    results = read_result_set(run_dir)  # tracks and objects of one set, never mixed
    messages = read_messages(run_dir / "features.jsonl")
    if not messages:
        raise VictimFusionError(
            f"{run_dir / 'features.jsonl'}: holds no message; nothing to evaluate"
        )
    folder = results["folder"]
    tracks = _with_keys(results["tracks"], folder / "tracks.json", ("tracks",))
    objects = _with_keys(results["objects"], folder / "objects.json", ("objects",))
    gt_path = run_dir / "ground_truth.json"
    grid = None
    if gt_path.is_file():
        truth = read_document(gt_path, ("feature_types", "objects"))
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
            f"{run_dir}: no ground_truth.json: the evaluation (chapter 6) compares what was "
            "found with where things truly are. A simulator run writes ground_truth.json; "
            "for a simulator run without it, name the scenario (--scenario NAME) to "
            "re-simulate it. A replay of a robot's recording has no ground truth: its report.html and "
            "`victimfusion export` list what it found; with the operator's verifications in a "
            "console run, `victimfusion learn` uses those as labels"
        )
    evaluation = evaluate_run(
        messages, truth, tracks, objects, config, match_distance, outlier_distance
    )
    return evaluation, grid, truth


def read_document(path: Path, keys: tuple[str, ...]) -> dict[str, Any]:
    """A JSON document of a run folder, with the keys the evaluation needs."""
    try:
        document = json.loads(path.read_text("utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise VictimFusionError(f"{path}: cannot be read as JSON: {exc}") from None
    return _with_keys(document, path, keys)


def _with_keys(document: Any, path: Path, keys: tuple[str, ...]) -> dict[str, Any]:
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
