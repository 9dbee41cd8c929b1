"""``victimfusion console`` and ``victimfusion export``: the operator's web page (thesis 4.6).

victimfusion console [SCENARIO|STREAM.jsonl] [--rate R] [--host H] [--port P] [--out DIR]
victimfusion console --resume RUN_DIR
victimfusion export RUN_DIR
"""

from __future__ import annotations

import signal
import threading
from pathlib import Path
from typing import Any

import typer

from ..errors import VictimFusionError
from ..output import default_run_dir
from .common import (
    RESUME_TO_LAST_GOOD_OPTION,
    err,
    fail,
    keep_good_journal,
    load_config_or_exit,
    out,
    say,
)

__all__ = ["console", "console_options", "export", "serve_scenario", "serve_stream"]


def console_options(
    host: str, port: int, public_read: bool, rate: float | None, snapshot_every: int = 5000
) -> Any:
    from ..console.session import ConsoleOptions

    return ConsoleOptions(
        host=host, port=port, public_read=public_read, rate=rate, snapshot_every=snapshot_every
    )


def config_document(cfg: Any) -> dict[str, Any]:
    """The config as the journal's meta keeps it (a map file by its absolute path)."""
    from ..runtime.pipeline import config_document as document

    return document(cfg)


def require_console() -> None:
    try:
        import fastapi  # noqa: F401
        import uvicorn  # noqa: F401
    except ImportError:
        raise fail(
            "the console needs FastAPI and uvicorn: pip install 'victimfusion[console]'"
        ) from None


def open_session(*args: Any, **kwargs: Any) -> Any:
    """A ConsoleSession, or exit 2 with the journal or address problem."""
    from ..console.session import ConsoleSession

    try:
        return ConsoleSession(*args, **kwargs)
    except (OSError, VictimFusionError) as exc:
        raise fail(f"console: {exc}") from None


def serve_console(session: Any, run_loop: Any) -> Any:
    """Start the server, print the URL, run the loop until Ctrl-C/SIGTERM (or the end)."""
    previous = None
    if threading.current_thread() is threading.main_thread():

        def _terminate(signum: int, frame: Any) -> None:
            raise KeyboardInterrupt

        previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        with session:
            host = session.options.host
            out.print(f"console: {session.url}", highlight=False, markup=False, soft_wrap=True)
            out.file.flush()
            if host not in ("127.0.0.1", "::1", "localhost"):
                say(
                    f"warning: serving on {host}, reachable from other machines; "
                    "the token is still required"
                )
            say(f"run folder: {session.run_dir}  (Ctrl-C ends the run)")
            return run_loop()
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def serve_scenario(
    scenario_name: str,
    config_path: Path | None,
    out_dir: Path | None,
    seed: int | None,
    options: Any,
    resume: bool = False,
) -> None:
    """Simulate a scenario and run it through the world model with the console (``run --console``).

    At the end (Ctrl-C) the run folder gets the same files as ``victimfusion run``.
    """
    from ..runtime.pipeline import Pipeline, config_from_meta, journaled_run
    from ..sim.runs import RunOutput, replay_config, simulator_inputs, write_run
    from ..sim.scenario import load_scenario
    from ..sim.simulator import simulate
    from ..world import WorldModel

    require_console()
    try:
        sc = load_scenario(scenario_name)
    except VictimFusionError as exc:
        raise fail(f"ScenarioError: {exc}") from None
    cfg = load_config_or_exit(config_path)
    run_dir = out_dir or default_run_dir(f"console-{sc.name}")
    say(f"simulating {sc.name} ...")
    try:
        sim = simulate(sc, seed=seed, config=cfg)
        run_dir.mkdir(parents=True, exist_ok=True)
        if not (run_dir / "map.yaml").is_file():
            sim.grid.save(run_dir / "map.yaml")
        document = replay_config(cfg, sc)
        if resume:  # the journaled run's config, whatever the files say now
            document = journaled_run(run_dir).raw.get("config", document)
        run_cfg = config_from_meta({"config": document}, run_dir)
        world = WorldModel.from_config(run_cfg)
    except (OSError, VictimFusionError) as exc:
        raise fail(str(exc)) from None
    meta = {
        "source": {"kind": "scenario", "name": str(scenario_name), "seed": sim.seed},
        "rate": options.rate,
        "config": document,
        "user_config": None if config_path is None else str(Path(config_path).resolve()),
    }
    session = open_session(
        run_dir,
        run_cfg,
        options,
        meta,
        sim.grid,
        resume,
        say=say,
    )

    pipeline = Pipeline.for_stream(simulator_inputs(sim), world=world, report=say)
    pipeline.write_to(run_dir, checkpoint_every=10.0, features=None)
    pipeline.with_console(session, total=len(sim.messages), unit="batches")
    try:
        stats = serve_console(session, pipeline.run)
    except OSError as exc:
        raise fail(f"console: {exc}") from None
    from ..evaluation import evaluate_run

    tracks, objects = world.tracks_document(), world.objects_document()
    evaluation = evaluate_run(sim.messages, sim.ground_truth, tracks, objects, cfg, 0.5, 0.3)
    write_run(RunOutput(sim, tracks, objects, evaluation, cfg, 0.0, 0.0), run_dir)
    say(f"{stats.summary()}; {len(objects['objects'])} objects -> {run_dir}/")


def serve_stream(
    stream: str,
    config_path: Path | None,
    out_dir: Path | None,
    options: Any,
    resume: bool = False,
) -> None:
    """Run a JSON-lines stream through the world model with the console."""
    from ..console.export import map_of
    from ..runtime import JsonlSource, SourceError
    from ..runtime.pipeline import Pipeline, run_config
    from ..world import WorldModel

    require_console()
    run_dir = out_dir or default_run_dir("console")
    try:
        # on a resume the journaled run's config, whatever the files say now
        cfg = run_config(run_dir) if resume else load_config_or_exit(config_path)
        world = WorldModel.from_config(cfg)
        grid = map_of(cfg)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    path = stream if stream == "-" else str(Path(stream).resolve())
    meta = {
        "source": {"kind": "jsonl", "path": path},
        "rate": options.rate,
        "config": cfg.model_dump(mode="json"),
    }
    session = open_session(run_dir, cfg, options, meta, grid, resume, say=say)

    def loop() -> Any:
        with JsonlSource(stream) as source:
            pipeline = Pipeline.for_stream(source, world=world, report=say)
            pipeline.write_to(run_dir, checkpoint_every=10.0, features=None)
            return pipeline.with_console(session).run()

    try:
        stats = serve_console(session, loop)
    except SourceError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(f"console: {exc}") from None
    say(f"{stats.summary()}; {len(world.objects())} objects -> {run_dir}/")


def console(
    source: str = typer.Argument(
        "moving-robot",
        metavar="[SOURCE]",
        help="A scenario to simulate (built-in name or YAML file) or a JSON-lines stream "
        "(*.jsonl, '-' for stdin).",
    ),
    rate: float | None = typer.Option(
        None,
        "--rate",
        min=0.0,
        max=1e6,
        help="Pace: stream seconds per second (default 1 = real time, or the resumed run's; "
        "0 = as fast as possible).",
    ),
    host: str = typer.Option(
        "127.0.0.1",
        "--host",
        help="Address to serve on; anything but loopback makes the page reachable from other "
        "machines (the token is still required).",
    ),
    port: int = typer.Option(8080, "--port", min=0, max=65535, help="TCP port (0: a free one)."),
    public_read: bool = typer.Option(
        False, "--public-read", help="Let anyone who reaches the page read it without the token."
    ),
    out_dir: Path | None = typer.Option(None, "--out", "-o", help="Run folder."),
    config: Path | None = typer.Option(None, "--config", "-c", help="YAML config file."),
    seed: int | None = typer.Option(None, "--seed", min=0, help="Simulator seed."),
    resume: Path | None = typer.Option(
        None, "--resume", help="Go on with the run in this folder: replay its journal first."
    ),
    snapshot_every: int = typer.Option(
        5000,
        "--snapshot-every",
        min=1,
        max=10**9,
        help="Store the state every N journaled messages (a resume replays only the rest).",
    ),
    resume_to_last_good: bool = RESUME_TO_LAST_GOOD_OPTION,
) -> None:
    """Serve the operator's web page: watch the search, confirm or reject victims (thesis 4.6).

    Prints the URL with its access token (http://127.0.0.1:8080/?token=...).
    """
    pace = None if rate == 0.0 else (1.0 if rate is None else rate)
    keep_good_journal(resume, resume_to_last_good)
    if resume is not None:
        from ..runtime.journal import JournalError
        from ..runtime.pipeline import journaled_run

        try:
            meta = journaled_run(resume)
        except JournalError as exc:
            raise fail(str(exc)) from None
        src = meta.source
        stored_rate = meta.raw.get("rate")
        options = console_options(
            host, port, public_read, stored_rate if rate is None else pace, snapshot_every
        )
        user_config = meta.user_config
        if src.get("kind") == "scenario":
            serve_scenario(
                src["name"],
                Path(user_config) if user_config else None,
                resume,
                src.get("seed"),
                options,
                resume=True,
            )
        elif src.get("kind") == "jsonl":
            serve_stream(src["path"], config, resume, options, resume=True)
        elif meta.command == "replay":
            raise fail(f"{resume}: the journal of a replay; resume it with "
                       f"victimfusion replay --console --resume {resume}")
        elif src.get("kind") == "bus":
            raise fail(f"{resume}: the journal of a run on the bus ({meta.command}); "
                       "it cannot be resumed (the bus's past frames cannot be asked for "
                       f"again); victimfusion export {resume} writes its victims")
        else:
            raise fail(f"{resume}: the journal does not say what its source was")
        return
    options = console_options(host, port, public_read, pace, snapshot_every)
    if source == "-" or source.endswith(".jsonl"):
        serve_stream(source, config, out_dir, options)
    else:
        serve_scenario(source, config, out_dir, seed, options)


def export(
    run_dir: Path = typer.Argument(
        ..., help="A run folder: of a console run (its journal: who verified what, when), or "
        "of run, track, replay or live (its objects.json)."
    ),
    out_dir: Path | None = typer.Option(
        None, "--out", "-o", help="Where to write (default: RUN_DIR/export)."
    ),
) -> None:
    """Write the victims list (CSV, GeoJSON-like JSON) and the map with victims (PNG)."""
    from ..console.export import export_run

    def progress(n: int) -> None:
        err.print(f"export: {n} journal entries replayed ...", highlight=False, markup=False)

    try:
        files = export_run(run_dir, out_dir, progress=progress)
    except (OSError, VictimFusionError) as exc:
        raise fail(str(exc)) from None
    for path in files.values():
        err.print(f"-> {path}", highlight=False, markup=False)
