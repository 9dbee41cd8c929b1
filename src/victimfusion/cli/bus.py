"""``victimfusion live``, ``node``, ``nodes``, ``detector start|stop``: the graph on a bus.

victimfusion live --config robot.yaml --recording BAG   the whole graph, one process
victimfusion live --ros2 --config robot.yaml            a ROS 2 robot (rmw_zenoh) as the sensors
victimfusion live ... --console                          with the operator's page
victimfusion node world|detectors|sensors --config ...  one node, its own process (Zenoh)
victimfusion node team --robots a,b                      the merge node of the robots' world models
victimfusion nodes --config ...                          the nodes heard, their status lines
victimfusion detector stop|start NAME --config ...       switch a detector on a running system

Ctrl-C or SIGTERM stops cleanly: the world model flushes, the result files
and the MCAP are written and closed.
"""

from __future__ import annotations

import json
import signal
import threading
import time
from pathlib import Path
from typing import Any

import typer
from rich.table import Table

from ..errors import VictimFusionError
from ..runtime import ResultFiles, Sink
from . import viz
from .common import (
    RESUME_TO_LAST_GOOD_OPTION,
    fail,
    keep_good_journal,
    load_config_or_exit,
    objects_table,
    out,
    say,
)

__all__ = ["detector_app", "live", "node", "nodes"]

CONFIG_OPTION = typer.Option(None, "--config", "-c", help="YAML config file (its bus: section).")
LISTEN_OPTION = typer.Option(
    None, "--listen", help="Zenoh endpoint to listen on (tcp/127.0.0.1:7447); repeatable; "
    "overrides bus.listen.")
CONNECT_OPTION = typer.Option(
    None, "--connect", help="Zenoh endpoint to connect to; repeatable; overrides bus.connect.")
ROBOT_OPTION = typer.Option(None, "--robot", help="The robot's name (overrides bus.robot).")


def _config(path: Path | None, listen: list[str] | None, connect: list[str] | None,
            robot: str | None = None) -> Any:
    cfg = load_config_or_exit(path)
    update: dict[str, Any] = {}
    if listen:
        update["listen"] = list(listen)
    if connect:
        update["connect"] = list(connect)
    if robot:
        update["robot"] = robot
    if update:
        try:
            bus_cfg = type(cfg.bus).model_validate({**cfg.bus.model_dump(), **update})
        except ValueError as exc:
            raise fail(f"bus options: {exc}") from None
        cfg = cfg.model_copy(update={"bus": bus_cfg})
    return cfg


def _stop_on_signals(stop: threading.Event) -> None:
    """Ctrl-C and SIGTERM set ``stop`` (the loops end cleanly, the outputs are written)."""
    def handler(signum: int, frame: Any) -> None:
        stop.set()

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def _world_sinks(out_dir: Path | None, options: viz.VizOptions) -> list[Sink]:
    sinks: list[Sink] = []
    if out_dir is not None:
        sinks.append(ResultFiles(out_dir))
    sinks.extend(viz.scene_sinks(options, out_dir, evidence=False))
    return sinks


CONSOLE_OPTION = typer.Option(
    False, "--console", help="Serve the operator console on the world model (see `victimfusion "
    "console`); the run goes on until Ctrl-C, the page shows a status line per node.")
CONSOLE_HOST_OPTION = typer.Option("127.0.0.1", "--host", help="With --console: address.")
CONSOLE_PORT_OPTION = typer.Option(8080, "--port", min=0, max=65535,
                                   help="With --console: port (0: any free one).")
PUBLIC_READ_OPTION = typer.Option(False, "--public-read",
                                  help="With --console: reads without the token.")
TOKEN_OPTION = typer.Option(
    None, "--token", envvar="VICTIMFUSION_TOKEN", show_envvar=True,
    help="world, team: the token a verification from the bus must carry (and the console's, "
    "with --console); default: a new one, printed at the start.")


def _console_session(cfg: Any, out_dir: Path, host: str, port: int, public_read: bool,
                     command: str, resume: bool = False, token: str | None = None) -> Any:
    """The console of a bus run (exit 2 without FastAPI, on a busy port or a used folder);
    ``token``: the console's, the same as the bus's decision token."""
    import dataclasses

    from .console_cmd import config_document, console_options, open_session, require_console

    require_console()
    meta = {"command": command, "source": {"kind": "bus"}, "config": config_document(cfg)}
    options = dataclasses.replace(console_options(host, port, public_read, None), token=token)
    return open_session(out_dir, cfg, options, meta, say=say, resume=resume)


def _resumed_world_config(run_dir: Path, cfg: Any) -> tuple[Any, bool]:
    """The config of the journaled ``node world`` run in ``run_dir``, on today's bus section,
    and whether that run had the console (exit 2 if the folder holds no journal of a world
    node on the bus)."""
    from ..runtime.pipeline import journaled_run

    try:
        meta = journaled_run(run_dir, command="node world", kind="bus")
        stored = meta.config()
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    return stored.model_copy(update={"bus": cfg.bus}), meta.raw.get("console") is not False


def _world_journal(cfg: Any, out_dir: Path | None, command: str,
                   resume: bool = False) -> tuple[Any, Path]:
    """The journal of a world node without a console (:class:`~victimfusion.runtime.journal.
    RunJournal`, as the console's): every accepted input in the run folder (``--out``, or a
    new ``runs/<command>-...``), a decision committed before its reply; on a resume, the
    snapshot and the entries after it first (exit 2 on a used folder or a damaged journal)."""
    from ..output import default_run_dir
    from ..runtime.journal import RunJournal
    from .console_cmd import config_document

    kind = command.split()[-1]
    out_dir = out_dir or default_run_dir(kind)
    meta = {"command": command, "source": {"kind": "bus"}, "console": False,
            "config": config_document(cfg)}
    try:
        journal = RunJournal(out_dir, cfg, meta, resume=resume, say=say)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    say(f"run folder: {out_dir} (the journal of every input and decision)")
    return journal, out_dir


def _inbox_after_journal(sinks: list[Sink]) -> Any:
    """An operator inbox for the ROS 2 station's decisions of a run without a console: its
    replies join ``sinks`` after the run's journal (:func:`_world_journal`), so a decision is
    on disk before it is answered, as with the console."""
    from ..runtime.merge import OperatorInbox

    inbox = OperatorInbox()
    sinks.append(inbox.replies)
    return inbox


def _pump(inbox: Any, world: Any) -> None:
    """Move the inbox's inputs to the world node's loop until it stops (as the console's)."""

    def pump() -> None:
        while not world.stop.is_set():
            item = inbox.get(0.1)
            if item is not None:
                world.submit(item)
        inbox.close()

    threading.Thread(target=pump, name="ros2-verification", daemon=True).start()


def _run_world(world: Any, session: Any) -> Any:
    """``world.run()``, with the console attached when there is one (its URL printed first)."""
    if session is None:
        return world.run()
    with session:
        out.print(f"console: {session.url}", highlight=False, markup=False, soft_wrap=True)
        out.file.flush()
        if session.options.host not in ("127.0.0.1", "::1", "localhost"):
            say(f"warning: serving on {session.options.host}, reachable from other machines; "
                "the token is still required")
        say(f"run folder: {session.run_dir}  (Ctrl-C ends the run)")
        session.feed(world.submit, world.stop, nodes=world.board.snapshot)
        return world.run()


def live(
    config: Path | None = CONFIG_OPTION,
    recording: Path | None = typer.Option(
        None, "--recording", help="Play this ROS 1/2 bag or MCAP as the sensors."),
    scenario: str | None = typer.Option(
        None, "--scenario", help="Or simulate this scenario (ideal, long-distance, "
        "moving-robot, or a file) as the robot's sensors and detectors."),
    rate: float = typer.Option(
        1.0, "--rate", min=0.001, max=1000.0,
        help="Play the recording at this multiple of its speed (detectors keep the newest "
        "frames if they fall behind)."),
    out_dir: Path | None = typer.Option(
        None, "--out", "-o", help="The run folder: tracks.json/objects.json at the end, the "
        "journal of every input and decision (default: a new runs/live-...)."),
    mcap: Path | None = viz.MCAP_OPTION,
    foxglove: bool = viz.FOXGLOVE_OPTION,
    foxglove_host: str = viz.FOXGLOVE_HOST_OPTION,
    foxglove_port: int = viz.FOXGLOVE_PORT_OPTION,
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print only errors."),
    ros2: bool = typer.Option(
        False, "--ros2", help="Join a ROS 2 system on rmw_zenoh (bus.ros2): publish the "
        "markers and objects there; without --recording/--scenario its cameras, tf and map "
        "are the sensors (runs until Ctrl-C)."),
    listen: list[str] | None = typer.Option(
        None, "--ros2-listen", help="Zenoh endpoint of the ROS 2 session (bus.ros2.listen)."),
    connect: list[str] | None = typer.Option(
        None, "--ros2-connect", help="Zenoh endpoint of the ROS 2 session, e.g. rmw_zenoh's "
        "router tcp/localhost:7447 (bus.ros2.connect)."),
    console: bool = CONSOLE_OPTION,
    console_host: str = CONSOLE_HOST_OPTION,
    console_port: int = CONSOLE_PORT_OPTION,
    public_read: bool = PUBLIC_READ_OPTION,
) -> None:
    """Run the whole graph in one process: sensors -> detectors -> world model (no bus to
    start). Ends with the recording, or on Ctrl-C; the objects are flushed and written.
    With --console it goes on after the recording until Ctrl-C (the operator verifies)."""
    from ..bus.nodes import DetectorNode, SensorNode, SimulatorNode, WorldNode
    from ..bus.transport import LocalBus

    cfg = load_config_or_exit(config)
    ros2 = ros2 or cfg.bus.ros2.enabled
    if (recording is not None and scenario is not None) or (
            recording is None and scenario is None and not ros2):
        raise fail("live needs one source: --recording BAG, --scenario NAME or --ros2")
    options = viz.VizOptions(mcap, mcap is None, foxglove, foxglove_host, foxglove_port, False)
    session = None
    if console:
        from ..output import default_run_dir

        out_dir = out_dir or default_run_dir("live")
        session = _console_session(cfg, out_dir, console_host, console_port, public_read, "live")
        journaled: Any = session
    else:  # no console: the same journal, before the replies
        journaled, out_dir = _world_journal(cfg, out_dir, "live")
    bus = LocalBus()
    ros = None
    operator = None  # the ROS 2 station's decisions without a console: their own inbox
    try:
        sinks = [*_world_sinks(out_dir, options), *journaled.sinks()]
        if ros2:
            from ..bus.ros2 import Ros2Outputs, open_ros2

            rcfg = cfg.bus.ros2.model_copy(update={
                k: list(v) for k, v in (("listen", listen), ("connect", connect)) if v})
            ros = open_ros2(rcfg)
            sinks.append(Ros2Outputs(ros, cfg))
            if rcfg.verification_topic and session is None:
                operator = _inbox_after_journal(sinks)
        world = WorldNode(bus, cfg, sinks, until_end=session is None and (
                          recording is not None or scenario is not None), report=say,
                          token=session.token if session is not None else None)
        if ros is not None and ros.config.verification_topic:
            from ..bus.ros2 import Ros2Verification

            inbox = session.inbox if session is not None else operator
            Ros2Verification(ros, inbox.submit, world.token, stamp=lambda: world.world.stamp,
                             on_error=world.status.error)
            if operator is not None:
                _pump(operator, world)
            if world.token_made and session is None:
                from ..bus.authority import TOKEN_ENV

                out.print(f"decisions from ROS 2 ({ros.config.verification_topic}) need the "
                          f"token {world.token} (or set ${TOKEN_ENV})", highlight=False,
                          markup=False, soft_wrap=True)
        if ros is not None and recording is None and scenario is None:
            from ..bus.ros2 import Ros2SensorNode

            detectors = DetectorNode(bus, cfg)
            sensors = Ros2SensorNode(bus, cfg, ros)
        elif scenario is not None:
            sensors = SimulatorNode(bus, cfg, scenario, rate=rate)
            detectors = None
        else:
            detectors = DetectorNode(bus, cfg)
            sensors = SensorNode(bus, cfg, recording, rate=rate)
    except VictimFusionError as exc:
        if ros is not None:
            ros.close()
        raise fail(str(exc)) from None
    _stop_on_signals(world.stop)
    errors: list[str] = []

    played = threading.Event()

    def play() -> None:
        try:
            sensors.run(world.stop, wait_for=["world"] if detectors is None
                        else ["detectors", "world"])
            played.set()
            if session is not None and not world.stop.is_set():
                say("the sensors have ended; the console stays open for verifications "
                    "(Ctrl-C ends)")
        except VictimFusionError as exc:
            errors.append(str(exc))
            world.stop.set()

    if session is not None:
        session.state.source_done = played.is_set

    threads = [threading.Thread(target=play, daemon=True)]
    if detectors is not None:
        threads.append(threading.Thread(target=detectors.run, args=(world.stop,),
                                        daemon=True))
    for t in threads:
        t.start()
    try:
        stats = _run_world(world, session)
    except OSError as exc:
        raise fail(f"console: {exc}") from None
    finally:
        world.stop.set()
        for t in threads:
            t.join(timeout=10)
        if ros is not None:
            ros.close()
    if errors:
        raise fail(errors[0])
    if not quiet:
        out.print(objects_table(world.world.objects(), title="Objects"))
        drops = {**sensors.status.dropped, **(detectors.status.dropped if detectors else {}),
                 **world.status.dropped}
        shown = ", ".join(f"{n} {k}" for k, n in sorted(drops.items()) if n) or "nothing"
        out.print(f"{stats.summary()}; dropped: {shown}", highlight=False, markup=False)
        if detectors is not None and recording is not None:
            line = _frames_taken(detectors.status, rate)
            if line:
                out.print(line, highlight=False, markup=False)


def _frames_taken(status, rate: float) -> str | None:
    """What the detectors saw of a recording played live, and what the drops cost."""
    received = status.counts["frames_in"]
    dropped = status.dropped["images"]
    if received == 0:
        return None
    taken = received - dropped
    if dropped == 0:
        return f"the detectors took all {received} camera frames (none dropped at --rate {rate:g})"
    return (
        f"the detectors took {taken} of {received} camera frames: {dropped} "
        f"({100.0 * dropped / received:.0f} %) were dropped because they could not keep up at "
        f"--rate {rate:g} (the bus keeps the newest frame); what is only in a dropped frame was "
        "never looked for. `victimfusion replay` takes every frame; or play it slower (--rate)"
    )


def node(
    name: str = typer.Argument(
        ..., help="world[-NAME], team[-NAME], detectors[-NAME], sensors[-NAME], "
        "simulator[-NAME]."),
    config: Path | None = CONFIG_OPTION,
    recording: Path | None = typer.Option(None, "--recording", help="sensors: the recording."),
    scenario: str | None = typer.Option(None, "--scenario", help="simulator: the scenario."),
    rate: float | None = typer.Option(
        1.0, "--rate", min=0.001, max=1000.0, help="sensors: multiple of the recording's "
        "speed."),
    camera: list[str] | None = typer.Option(
        None, "--camera", help="detectors: only this camera (repeatable)."),
    wait_for: list[str] | None = typer.Option(
        None, "--wait-for", help="sensors: start once these nodes are heard (repeatable)."),
    out_dir: Path | None = typer.Option(
        None, "--out", "-o", help="world: the run folder (results, the journal of every "
        "input and decision; default: a new runs/world-...)."),
    until_end: bool = typer.Option(
        False, "--until-end", help="world: stop after the sensors' last frame."),
    robots: str | None = typer.Option(
        None, "--robots", help="world: take the features of these robots (a,b); their "
        "names go into the batches. Default: bus.robot. team: merge the world models of "
        "these robots (each a world node with --prefix ROBOT/world)."),
    prefix: str = typer.Option(
        "world", "--prefix", help="world: publish tracks/objects and serve verification "
        "under this (world, or ROBOT/world for a robot's own world model under a team "
        "merge node)."),
    seed: int | None = typer.Option(None, "--seed", help="simulator: the simulator's seed."),
    mcap: Path | None = viz.MCAP_OPTION,
    foxglove: bool = viz.FOXGLOVE_OPTION,
    foxglove_host: str = viz.FOXGLOVE_HOST_OPTION,
    foxglove_port: int = viz.FOXGLOVE_PORT_OPTION,
    listen: list[str] | None = LISTEN_OPTION,
    connect: list[str] | None = CONNECT_OPTION,
    robot: str | None = ROBOT_OPTION,
    console: bool = CONSOLE_OPTION,
    console_host: str = CONSOLE_HOST_OPTION,
    console_port: int = CONSOLE_PORT_OPTION,
    public_read: bool = PUBLIC_READ_OPTION,
    resume: Path | None = typer.Option(
        None, "--resume", help="world: go on with the `node world` run in this folder after "
        "a crash or restart: its journal's state and every decision first (snapshot + the "
        "entries after it), then the bus's new inputs (with the console if that run had it)."),
    resume_to_last_good: bool = RESUME_TO_LAST_GOOD_OPTION,
    token: str | None = TOKEN_OPTION,
) -> None:
    """Run one node as its own process on the bus (Zenoh). Ctrl-C/SIGTERM stops it cleanly.
    ``world --console`` serves the operator console on this world model; ``world --resume
    DIR`` restarts it from its journal."""
    from ..bus.authority import TOKEN_ENV, decision_token
    from ..bus.nodes import DetectorNode, SensorNode, SimulatorNode, WorldNode
    from ..bus.transport import ZenohBus

    if not name.startswith(("world", "team", "detector", "sensors", "simulator")):
        raise fail(f"node {name!r}: unknown; accepted: world[-NAME], team[-NAME], "
                   "detectors[-NAME], sensors[-NAME], simulator[-NAME]")
    if (console and not name.startswith("world")) or (
            resume is not None and not name.startswith(("world", "team"))):
        raise fail(f"node {name}: --console and --resume are for the world node (--resume "
                   "also for the team station)")
    cfg = _config(config, listen, connect, robot)
    keep_good_journal(resume, resume_to_last_good)
    if resume is not None and name.startswith("team"):  # the station's decisions first
        out_dir = resume
    elif resume is not None:  # the same run folder, its journal's config and decisions
        cfg, had_console = _resumed_world_config(resume, cfg)
        out_dir, console = resume, console or had_console
    session = journal = None
    token, made = decision_token(token)
    if console:
        from ..output import default_run_dir

        out_dir = out_dir or default_run_dir("world")
        session = _console_session(cfg, out_dir, console_host, console_port, public_read,
                                   "node world", resume=resume is not None, token=token)
    elif name.startswith("world"):  # no console: the same journal, before the replies
        journal, out_dir = _world_journal(cfg, out_dir, "node world", resume=resume is not None)
    if made and name.startswith(("world", "team")):
        out.print(f"{name}: decisions over the bus need the token {token} (give it to this "
                  f"node with --token or ${TOKEN_ENV})", highlight=False, markup=False,
                  soft_wrap=True)
        out.file.flush()
    stop = threading.Event()
    _stop_on_signals(stop)
    try:
        bus = ZenohBus(cfg.bus)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    try:
        if name.startswith("team"):
            from ..bus.team import TeamNode

            names = [r.strip() for r in (robots or "").split(",") if r.strip()]
            team = TeamNode(bus, cfg, names, out_dir=out_dir, report=say, name=name,
                            token=token, resume=resume is not None)
            team.stop = stop
            team.run()
            say(f"{name}: {len(team.model.objects())} objects from {', '.join(names)}")
        elif name.startswith("world"):
            options = viz.VizOptions(mcap, mcap is None, foxglove, foxglove_host,
                                     foxglove_port, False)
            names = [r.strip() for r in robots.split(",") if r.strip()] if robots else None
            journaled = session if session is not None else journal
            world = WorldNode(bus, cfg, [*_world_sinks(out_dir, options), *journaled.sinks()],
                              until_end=until_end, report=say, name=name, robots=names,
                              prefix=prefix, token=token)
            world.stop = stop
            world.prelude = journaled.resumed_inputs()
            try:
                stats = _run_world(world, session)
            except OSError as exc:
                raise fail(f"console: {exc}") from None
            say(f"world: {stats.summary()}; {len(world.world.objects())} objects")
        elif name.startswith("detector"):
            DetectorNode(bus, cfg, cameras=camera or None, name=name).run(stop)
        elif name.startswith("simulator"):
            if scenario is None:
                raise fail("node simulator needs --scenario NAME")
            SimulatorNode(bus, cfg, scenario, rate=rate, seed=seed, name=name).run(
                stop, wait_for=wait_for or ())
        elif name.startswith("sensors"):
            if recording is None:
                raise fail("node sensors needs --recording BAG")
            SensorNode(bus, cfg, recording, rate=rate, name=name).run(
                stop, wait_for=wait_for or ())
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    finally:
        bus.close()


def nodes(
    config: Path | None = CONFIG_OPTION,
    wait: float = typer.Option(1.5, "--wait", min=0.1, max=60.0,
                               help="Seconds to listen for status lines."),
    as_json: bool = typer.Option(False, "--json", help="Print the status lines as JSON."),
    listen: list[str] | None = LISTEN_OPTION,
    connect: list[str] | None = CONNECT_OPTION,
) -> None:
    """List the nodes heard on the bus with their status lines."""
    from ..bus.status import StatusBoard
    from ..bus.transport import ZenohBus

    cfg = _config(config, listen, connect)
    try:
        bus = ZenohBus(cfg.bus)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    try:
        board = StatusBoard(bus, cfg.bus.stale_after_s)
        time.sleep(wait)
        lines = board.snapshot()
    finally:
        bus.close()
    if as_json:
        out.print_json(json.dumps(lines))
        return
    if not lines:
        raise fail(f"no node heard within {wait} s (bus: connect {cfg.bus.connect})", code=1)
    table = Table(title="Nodes", title_justify="left")
    for col in ("node", "kind", "state", "rate", "in", "out", "dropped", "last error"):
        table.add_column(col)
    for name, line in sorted(lines.items()):
        state = "stale" if line["stale"] and line.get("state") != "stopped" else line["state"]
        dropped = ", ".join(f"{k} {v}" for k, v in line.get("dropped", {}).items()) or "-"
        table.add_row(name, line["kind"], state, f"{line['rate_hz']:.1f}/s",
                      str(line["frames_in"]), str(line["frames_out"]), dropped,
                      line.get("last_error") or "-")
    out.print(table)


detector_app = typer.Typer(help="Switch a detector on a running system.", no_args_is_help=True)


def _switch(name: str, enabled: bool, config: Path | None, listen: list[str] | None,
            connect: list[str] | None) -> None:
    from ..bus import topics
    from ..bus.transport import ZenohBus

    cfg = _config(config, listen, connect)
    try:
        bus = ZenohBus(cfg.bus)
    except VictimFusionError as exc:
        raise fail(str(exc)) from None
    try:
        answers = bus.request(topics.DETECTOR_CONTROL,
                              json.dumps({"detector": name, "enabled": enabled}).encode(),
                              timeout_s=3.0)
    finally:
        bus.close()
    if not answers:
        raise fail(f"detector {name!r}: no running detector node has it (victimfusion nodes "
                   "lists the nodes)")
    for answer in answers:
        a = json.loads(answer)
        say(f"{a['node']}: {a['detector']} {'started' if a['enabled'] else 'stopped'}")


@detector_app.command("start")
def detector_start(
    name: str = typer.Argument(..., help="The detector's name (the config's detectors:)."),
    config: Path | None = CONFIG_OPTION,
    listen: list[str] | None = LISTEN_OPTION,
    connect: list[str] | None = CONNECT_OPTION,
) -> None:
    """Start a detector that was stopped (its node takes the next frames)."""
    _switch(name, True, config, listen, connect)


@detector_app.command("stop")
def detector_stop(
    name: str = typer.Argument(..., help="The detector's name (the config's detectors:)."),
    config: Path | None = CONFIG_OPTION,
    listen: list[str] | None = LISTEN_OPTION,
    connect: list[str] | None = CONNECT_OPTION,
) -> None:
    """Stop a detector on a running system (the world model keeps its tracks)."""
    _switch(name, False, config, listen, connect)
