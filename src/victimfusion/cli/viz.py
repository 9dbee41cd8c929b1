"""``--mcap`` / ``--foxglove`` / ``--rate``: the scene outputs any command can add to its loop.

A command declares the options with the ``*_OPTION`` defaults below, puts
them in :class:`VizOptions` and gets its sinks from :func:`scene_sinks`::

    def replay(..., mcap: Path | None = MCAP_OPTION, no_mcap: bool = NO_MCAP_OPTION,
               foxglove: bool = FOXGLOVE_OPTION, foxglove_host: str = FOXGLOVE_HOST_OPTION,
               foxglove_port: int = FOXGLOVE_PORT_OPTION,
               foxglove_keep: bool = FOXGLOVE_KEEP_OPTION):
        viz = VizOptions(mcap, no_mcap, foxglove, foxglove_host, foxglove_port, foxglove_keep)
        sinks = scene_sinks(viz, out_dir)        # exits 2 with a clear error
        pipeline.sinks.extend(sinks); pipeline.run()   # runtime.pipeline.Pipeline
        finish_scene(sinks)                      # --foxglove-keep: serve until Ctrl-C

Without the ``viz`` extra (foxglove-sdk), the default ``DIR/run.mcap`` is
skipped with a one-line note; an explicit ``--mcap FILE`` or ``--foxglove``
is an error naming ``pip install 'victimfusion[viz]'``.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import typer

from ..geometry.grid import OccupancyGrid
from ..runtime.evidence import EvidenceStrips
from ..runtime.foxglove_out import DEFAULT_HOST, DEFAULT_PORT
from ..runtime.loop import Sink
from .common import fail, say

__all__ = [
    "FOXGLOVE_HOST_OPTION",
    "FOXGLOVE_KEEP_OPTION",
    "FOXGLOVE_OPTION",
    "FOXGLOVE_PORT_OPTION",
    "MCAP_NAME",
    "MCAP_OPTION",
    "NO_MCAP_OPTION",
    "RATE_OPTION",
    "VizOptions",
    "finish_scene",
    "scene_sinks",
    "written_files",
]

#: The MCAP file of a run folder.
MCAP_NAME = "run.mcap"

MCAP_OPTION = typer.Option(
    None,
    "--mcap",
    dir_okay=False,
    help=f"Write the run for Foxglove to this MCAP file (default: {MCAP_NAME} in the run folder).",
)
NO_MCAP_OPTION = typer.Option(False, "--no-mcap", help=f"Do not write {MCAP_NAME}.")
FOXGLOVE_OPTION = typer.Option(
    False, "--foxglove", help="Serve the run live to Foxglove (WebSocket, foxglove-sdk)."
)
FOXGLOVE_HOST_OPTION = typer.Option(
    DEFAULT_HOST,
    "--foxglove-host",
    help="Address the live view listens on (0.0.0.0 serves the whole network).",
)
FOXGLOVE_PORT_OPTION = typer.Option(
    DEFAULT_PORT, "--foxglove-port", min=0, max=65535, help="Port of the live view (0: any free)."
)
FOXGLOVE_KEEP_OPTION = typer.Option(
    False, "--foxglove-keep", help="After the run, keep serving its final state until Ctrl-C."
)
RATE_OPTION = typer.Option(
    None,
    "--rate",
    min=1e-3,
    max=1e6,
    help="Play the stream at RATE x its own time (1 = real time, to watch it live); "
    "default as fast as possible.",
)


@dataclass(frozen=True)
class VizOptions:
    """The scene options of a command (see the module docstring)."""

    mcap: Path | None = None
    no_mcap: bool = False
    foxglove: bool = False
    foxglove_host: str = DEFAULT_HOST
    foxglove_port: int = DEFAULT_PORT
    foxglove_keep: bool = False


def scene_sinks(
    options: VizOptions,
    out_dir: Path | None,
    grid: OccupancyGrid | None = None,
    evidence: bool = True,
    note: Callable[[str], None] = say,
) -> list[Sink]:
    """The sinks the options ask for: the live server, the MCAP writer, the evidence strips.

    Args:
        options: The command's options.
        out_dir: The run folder (``run.mcap`` and ``evidence/`` go there); None
            writes an MCAP only with an explicit ``--mcap``.
        grid: A map to publish at the start (else the source's ``MapUpdate``).
        evidence: Add :class:`~victimfusion.runtime.evidence.EvidenceStrips`
            for ``out_dir/evidence`` (it writes only when annotated images arrive).
        note: Gets the one-line notes (the skipped default MCAP, the server's address).

    Raises:
        typer.Exit: (code 2) conflicting options, or foxglove-sdk missing for an
            output the user asked for by name.
    """
    from ..runtime.scene import VizUnavailable

    if options.mcap is not None and options.no_mcap:
        raise fail("--mcap and --no-mcap contradict each other: give one of them")
    sinks: list[Sink] = []
    # the server first: if its port is taken, it fails before the MCAP file is opened
    if options.foxglove:
        from ..runtime.foxglove_out import FoxgloveServer

        try:
            sinks.append(
                FoxgloveServer(
                    host=options.foxglove_host,
                    port=options.foxglove_port,
                    grid=grid,
                    keep_open=options.foxglove_keep,
                    announce=lambda url: note(
                        f"live view: {url} (in Foxglove: Open connection, Foxglove WebSocket)"
                    ),
                )
            )
        except VizUnavailable as exc:
            raise fail(str(exc)) from None
    mcap_path = options.mcap
    if mcap_path is None and not options.no_mcap and out_dir is not None:
        mcap_path = out_dir / MCAP_NAME
    if mcap_path is not None:
        from ..runtime.mcap_out import McapWriter

        try:
            sinks.append(McapWriter(mcap_path, grid=grid))
        except VizUnavailable as exc:
            if options.mcap is not None:
                raise fail(str(exc)) from None
            note(
                f"note: {MCAP_NAME} not written: foxglove-sdk is not installed "
                f"(pip install 'victimfusion[viz]'; --no-mcap hides this note)"
            )
    if evidence and out_dir is not None:
        sinks.append(EvidenceStrips(out_dir / "evidence"))
    return sinks


def written_files(sinks: Sequence[Sink]) -> list[Path]:
    """The files the scene sinks wrote (the MCAP file, the evidence strips)."""
    from ..runtime.mcap_out import McapWriter

    files: list[Path] = []
    for sink in sinks:
        if isinstance(sink, McapWriter) and sink.path.is_file():
            files.append(sink.path)
        elif isinstance(sink, EvidenceStrips) and sink.written:
            files.append(sink.out_dir)
    return files


def finish_scene(
    sinks: Sequence[Sink],
    note: Callable[[str], None] = say,
    wait: Callable[[float], None] = time.sleep,
) -> None:
    """With ``--foxglove-keep``: serve the final state until Ctrl-C, then stop the server."""
    from ..runtime.foxglove_out import FoxgloveServer

    servers = [s for s in sinks if isinstance(s, FoxgloveServer) and s.keep_open]
    if not servers:
        return
    note(f"serving the final state on {servers[0].url}; Ctrl-C to stop")
    try:
        while True:
            wait(3600.0)
    except KeyboardInterrupt:
        pass
    finally:
        for server in servers:
            server.close()
