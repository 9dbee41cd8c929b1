"""``victimfusion replay``: a robot's recording (ROS 1/2 bag, MCAP) through detectors and world.

Writes a run folder::

    features.jsonl   every FeatureBatch the detectors sent (`victimfusion track` reads it)
    tracks.json      feature tracks at the end of the recording
    objects.json     objects at the end of the recording
    manifest.json    stamp and SHA-256 of tracks.json and objects.json
    run.mcap         map, tf, tracks, objects and annotated images for Foxglove (viz extra)
    evidence/        the best view of each object (object-N.jpg, index.json)
    config.yaml      the config used (standing alone), with the recording's last map
    map.yaml, .pgm   the recording's last OccupancyGrid (when it has one)
"""

from __future__ import annotations

import time
from pathlib import Path

import typer
import yaml
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from ..errors import VictimFusionError
from ..output import default_run_dir, save_map
from ..runtime import Input, RunStats, Sink, atomic_write_text
from ..runtime.events import Progress as ProgressEvent
from ..world import Update, WorldModel
from . import viz
from .common import (
    CHECKPOINT_HELP,
    DEFAULT_CHECKPOINT_S,
    RESUME_TO_LAST_GOOD_OPTION,
    Signals,
    check_out_dir,
    checkpoint_seconds,
    err,
    fail,
    keep_good_journal,
    load_config_or_exit,
    objects_table,
    out,
    say,
    terminate_as_interrupt,
)

__all__ = ["replay"]


class _ProgressSink(Sink):
    """Stream time, frames per second and objects found, on a rich progress bar."""

    def __init__(self, progress: Progress, name: str) -> None:
        self.progress = progress
        self.task = progress.add_task(name, total=None, fps=0.0, objects=0, stream="0.0 s")
        self.frames = 0
        self.objects = 0
        self._t0 = time.perf_counter()

    def data(self, item: Input) -> None:
        event = item.event(ProgressEvent)
        if event is None:
            return
        done, total, unit = event.as_tuple()
        self.frames += 1
        fps = self.frames / max(time.perf_counter() - self._t0, 1e-9)
        self.progress.update(
            self.task, completed=done, total=total or None, fps=fps, objects=self.objects,
            stream=f"{done:.1f}/{total:.1f} {unit}" if total else f"{done:.1f} {unit}",
        )

    def update(self, item: Input | None, update: Update) -> None:
        if update.objects is not None:
            self.objects = len(update.objects)
            self.progress.update(self.task, objects=self.objects)


def _config_document(cfg, has_map: bool) -> str:
    document = cfg.model_dump(mode="json")
    document["inherit"] = False
    if has_map and cfg.map.file is None:
        document["map"] = {**document["map"], "file": "map.yaml", "kind": "grid"}
    note = (
        "# The config of this replay, standing alone. Its map is the recording's last\n"
        "# OccupancyGrid (the replay used each map as it arrived), so\n"
        "# `victimfusion track features.jsonl --config config.yaml` re-tracks the features.\n"
    )
    return note + yaml.safe_dump(document, sort_keys=False)


def _topics_table(rec, source_plan) -> Table:
    feeds = source_plan.feeds()
    table = Table(title=f"Topics of {rec.path}", title_justify="left")
    for col in ("topic", "type", "messages", "rate", "feeds"):
        table.add_column(col, justify="right" if col in ("messages", "rate") else "left")
    for t in rec.topics():
        rate = f"{t.rate_hz:.1f} Hz" if t.rate_hz is not None else "-"
        table.add_row(t.name, t.msgtype, str(t.count), rate, feeds.get(t.name, "-"))
    return table


def _list(rec, cfg) -> None:
    from ..runtime.detect_stage import detectors_for
    from ..runtime.recording import plan_topics

    plan = plan_topics(cfg, rec.topics())
    out.print(_topics_table(rec, plan))
    out.print(f"{rec.duration:.1f} s of recording", highlight=False)
    for name, cam in plan.cameras.items():
        if not cam.images:
            out.print(f"camera {name}: none of its topics is in the recording", highlight=False)
            continue
        inputs = ", ".join(f"{k} {v}" for k, v in cam.images.items())
        info = cam.camera_info or (
            f"calibration {cam.config.camera_file}" if cam.config.camera_file else "NONE"
        )
        try:
            names = [d.name for d in detectors_for(cfg, cam.images, cam.config.detectors)]
        except VictimFusionError as exc:
            raise fail(str(exc)) from None
        out.print(
            f"camera {name}: {inputs}; camera info {info}; detectors: "
            f"{', '.join(names) or '(none)'}",
            highlight=False, markup=False,
        )
    for problem in plan.problems:
        out.print(f"note: {problem}", highlight=False, markup=False)


def replay(
    recording: Path | None = typer.Argument(
        None, help="A ROS 1 .bag, a ROS 2 bag folder (sqlite3 or MCAP) or an .mcap file "
        "(with --resume: the journaled run's)."
    ),
    out_dir: Path | None = typer.Option(
        None, "--out", "-o", help="Output folder (default: a new folder under runs/)."
    ),
    config: Path | None = typer.Option(None, "--config", "-c", help="YAML config file."),
    rate: float | None = typer.Option(
        None, "--rate", min=0.001, max=1000.0,
        help="Play at this multiple of the recording's speed (1.0: as recorded); "
        "default: as fast as possible.",
    ),
    list_topics: bool = typer.Option(
        False, "--list", help="List the topics, their types, counts and rates, and what each "
        "feeds; replay nothing.",
    ),
    checkpoint: float | None = typer.Option(
        f"{DEFAULT_CHECKPOINT_S:g}", "--checkpoint", metavar="N|off", parser=checkpoint_seconds,
        help=CHECKPOINT_HELP,
    ),
    mcap: Path | None = viz.MCAP_OPTION,
    no_mcap: bool = viz.NO_MCAP_OPTION,
    foxglove: bool = viz.FOXGLOVE_OPTION,
    foxglove_host: str = viz.FOXGLOVE_HOST_OPTION,
    foxglove_port: int = viz.FOXGLOVE_PORT_OPTION,
    foxglove_keep: bool = viz.FOXGLOVE_KEEP_OPTION,
    console: bool = typer.Option(
        False, "--console", help="Serve the operator console while the recording plays "
        "(at --rate, default 1 = as recorded; see `victimfusion console`)."
    ),
    console_host: str = typer.Option("127.0.0.1", "--host", help="With --console: address."),
    console_port: int = typer.Option(
        8080, "--port", min=0, max=65535, help="With --console: port (0: any free one)."
    ),
    resume: Path | None = typer.Option(
        None, "--resume", help="Go on with the console run in this folder: re-read its "
        "recording, restore the journal's state (snapshot + the entries after it), keep every "
        "decision, and continue after the last frame it had taken (implies --console)."
    ),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print only errors."),
    example: bool = typer.Option(
        False, "--example", help="Replay the demo recording (`victimfusion demo`; written to "
        "runs/demo-recording/ first if it is not there)."
    ),
    resume_to_last_good: bool = RESUME_TO_LAST_GOOD_OPTION,
) -> None:
    """Replay a robot's recording: camera images, CameraInfo, tf and map through the detectors
    and the world model; write features.jsonl, tracks.json and objects.json.

    The config's `sensors:` section says which topics feed which detector input
    (`victimfusion replay --list RECORDING` shows it). Messages that cannot be used
    are reported with their topic and stamp and skipped. Ctrl-C or SIGTERM stops the
    replay and writes the results so far (exit 130, or 143 for SIGTERM). The run folder also gets
    run.mcap (map, tf, tracks, objects, the detectors' annotated images; open it in
    Foxglove) and evidence/ (the best view of each object); --foxglove serves it live.
    """
    from ..errors import RecordingError
    from ..runtime.pipeline import Pipeline
    from ..runtime.recording import Recording

    keep_good_journal(resume, resume_to_last_good)
    if resume is not None:  # the journaled run's recording, config, rate and folder
        recording, cfg, rate = _resumed(resume, recording, config, rate)
        out_dir, console = resume, True
        if mcap is None and not no_mcap:  # the first part's run.mcap is kept
            mcap = resume / "run-resumed.mcap"
    else:
        if example:
            recording = _example_recording(recording)
        if recording is None:
            raise fail("replay needs a RECORDING (or --example, or --resume RUN_DIR)")
        cfg = load_config_or_exit(config)
    signals = Signals()
    rec = Recording(recording)
    try:
        rec.__enter__()
    except RecordingError as exc:
        raise fail(str(exc)) from None
    try:
        if list_topics:
            _list(rec, cfg)
            return
        out_dir = out_dir or default_run_dir("replay")
        check_out_dir(out_dir)  # before any frame is decoded, not after the replay
        options = viz.VizOptions(
            mcap, no_mcap, foxglove, foxglove_host, foxglove_port, foxglove_keep
        )
        scene = viz.scene_sinks(options, out_dir)  # exits 2 on contradicting options
        try:
            pipeline = Pipeline.for_recording(rec, cfg, annotate=bool(scene), rate=rate,
                                              report=say)
        except VictimFusionError as exc:
            raise fail(str(exc)) from None
        source, world = pipeline.source, pipeline.world
        for name, needs in pipeline.detector_stage.unused().items():
            say(f"note: detector {name} needs {' and '.join(needs)}: no camera of the "
                "recording has them, it does not run")
        if console:
            stats = _run_with_console(pipeline, cfg, out_dir, checkpoint, scene, console_host,
                                      console_port, resume=resume is not None)
        else:
            stats = _run(pipeline, out_dir, quiet, checkpoint, scene, signals)
        grid = source.grid
        try:
            if grid is not None:
                save_map(grid, out_dir)
            atomic_write_text(out_dir / "config.yaml", _config_document(cfg, grid is not None))
        except (OSError, VictimFusionError) as exc:
            raise fail(f"{out_dir}: cannot write output: {exc}") from None
    finally:
        rec.__exit__(None, None, None)
    stopped = stats.interrupted and not console  # Ctrl-C is how a console session ends
    if stopped:
        say(f"interrupted: the results so far are in {out_dir}")
    _summary(source, world, stats, out_dir, quiet, viz.written_files(scene))
    _findings_and_report(cfg, source.grid, out_dir, source.recording.name, quiet)
    if stopped:
        raise typer.Exit(signals.exit_code)
    viz.finish_scene(scene)


def _run(pipeline, out_dir: Path, quiet: bool, checkpoint: float | None,
         scene: list[Sink], signals: Signals) -> RunStats:
    pipeline.write_to(out_dir, checkpoint_every=checkpoint).sinks.extend(scene)
    with terminate_as_interrupt(signals=signals), Progress(
        TextColumn("[bold]replaying[/] {task.description}"),
        BarColumn(),
        TextColumn("{task.fields[stream]}"),
        TextColumn("{task.fields[fps]:.1f} frames/s"),
        TextColumn("{task.fields[objects]} objects"),
        TimeElapsedColumn(),
        console=err,
        transient=True,
        disable=quiet or not err.is_terminal,
    ) as progress:
        pipeline.sinks.append(_ProgressSink(progress, pipeline.source.recording.name))
        try:
            return pipeline.run()
        except OSError as exc:
            raise fail(
                f"{out_dir}: cannot write output: {exc.strerror}; the files of the last "
                "complete write (if any) are intact"
            ) from None
        except VictimFusionError as exc:  # a damaged recording: what was read is written
            raise fail(f"{exc}; the results up to there are in {out_dir}") from None


def _example_recording(recording: Path | None) -> Path:
    """The demo recording's path (written first when it is not there yet)."""
    if recording is not None:
        raise fail("--example replays the demo recording: give no RECORDING with it")
    from .demo import FORMATS, write_demo

    path = Path("runs/demo-recording") / FORMATS["mcap"][0]
    if not (path / "metadata.yaml").is_file():
        say(f"writing the demo recording to {path} (victimfusion demo) ...")
        write_demo(path.parent, ["mcap"])
    return path


def _findings_and_report(cfg, grid, out_dir: Path, name: str, quiet: bool) -> None:
    """Print the victims and QR texts found and write report.html (as `run` does)."""
    import json

    from ..report.recording import findings, findings_lines, write_recording_report

    try:
        report = write_recording_report(out_dir, cfg, grid, f"victimfusion replay: {name}")
        tracks = json.loads((out_dir / "tracks.json").read_text())["tracks"]
        objects = json.loads((out_dir / "objects.json").read_text())["objects"]
    except (OSError, ValueError, KeyError) as exc:
        say(f"warning: {out_dir}: no report.html: {exc}")
        return
    if quiet:
        return
    for line in findings_lines(findings(objects, tracks)):
        out.print(line, highlight=False, markup=False)
    out.print(f"report: {report} (open it in a browser)", highlight=False, markup=False)


def _resumed(run_dir: Path, recording: Path | None, config: Path | None,
             rate: float | None) -> tuple[Path, object, float | None]:
    """(recording, config, rate) of a journaled replay, to resume it (exit 2 if it is not one)."""
    from ..runtime.pipeline import journaled_run

    try:
        meta = journaled_run(run_dir, command="replay")
        cfg = meta.config() if meta.has_config else load_config_or_exit(config)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    if recording is None:
        recording = Path(meta.recording)
    elif recording.resolve() != Path(meta.recording).resolve():
        say(f"note: {run_dir} was a replay of {meta.recording}; resuming with {recording}")
    return recording, cfg, rate if rate is not None else meta.rate


def _run_with_console(pipeline, cfg, out_dir: Path, checkpoint: float | None,
                      scene: list[Sink], host: str, port: int,
                      resume: bool = False) -> RunStats:
    """The replay with the operator's page: verifications merged into the recording's inputs.

    With ``resume``: the journal's state first, then the recording after the inputs it took
    (the detectors see the frames again, so the inputs are the same; only the rest reaches
    the world model); features.jsonl of the first part is kept, the rest goes to
    features-resumed.jsonl.
    """
    from ..runtime.pipeline import config_document
    from .console_cmd import console_options, open_session, require_console, serve_console

    require_console()
    pace = 1.0 if pipeline.rate is None else pipeline.rate
    options = console_options(host, port, False, pace)
    meta = {"command": "replay", "recording": str(Path(pipeline.source.recording.path).resolve()),
            "rate": pace, "config": config_document(cfg)}
    session = open_session(out_dir, cfg, options, say=say, meta=meta, resume=resume)
    features = "features-resumed.jsonl" if resume else "features.jsonl"
    pipeline.write_to(out_dir, checkpoint_every=checkpoint, features=features)
    pipeline.sinks.extend(scene)
    pipeline.with_console(session)
    try:
        return serve_console(session, pipeline.run)
    except OSError as exc:
        raise fail(f"console: {exc}") from None


def _summary(source, world: WorldModel, stats: RunStats, out_dir: Path, quiet: bool,
             scene_files: list[Path]) -> None:
    counts = source.counts
    frames = {name: s.counts["frames"] for name, s in source.streams.items()}
    samples = {name: s.counts["samples"] for name, s in getattr(source, "life", {}).items()}
    dropped = {
        k: v for k, v in sorted(counts.items())
        if k not in ("messages", "maps") and not k.endswith("_readings") and v
    }
    if sum(frames.values()) + sum(samples.values()) == 0:
        why = ", ".join(f"{k} {v}" for k, v in dropped.items()) or "no camera image decoded"
        raise fail(
            f"{source.recording.path}: no camera frame could be made from the recording "
            f"({why}); nothing was detected"
        )
    if quiet:
        return
    objects = world.objects()
    out.print(objects_table(objects, title=f"Objects after {source.recording.name}"))
    made = ", ".join(f"{n} {name}" for name, n in frames.items())
    made = f"{made} frames" if frames else ""
    if samples:  # CO2 readings and audio blocks (7.1)
        made += (", " if made else "") + ", ".join(f"{n} {name}" for name, n in samples.items())
        made += " samples"
    out.print(
        f"{made} -> {stats.accepted} feature batches; {len(world.tracks())} tracks, "
        f"{len(objects)} objects -> {out_dir}/features.jsonl, tracks.json, objects.json"
        + "".join(f", {p.name}" for p in scene_files),
        highlight=False, markup=False,
    )
    if dropped:
        out.print(
            "not used: " + ", ".join(f"{k} {v}" for k, v in dropped.items()),
            highlight=False, markup=False,
        )

